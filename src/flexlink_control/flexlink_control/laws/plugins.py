"""Control laws as plugins: the Python entry-point group ``flexlink.controllers`` (pure:
no ROS import).

A package makes a law a controller of the suite by declaring, in its packaging::

    [project.entry-points."flexlink.controllers"]
    my_pd = "my_package:PLUGIN"

where ``PLUGIN`` is a :class:`ControllerPlugin` (or a function of no arguments that
returns one). The built-in laws register the same way (``flexlink_control``'s own
``setup.py``); there is no other list. ``launch.py --controller NAME``, ``standby:``,
``switch_controller.py --to NAME`` and the node that hosts a plugin
(:mod:`flexlink_control.node.controller_node`) all look names up here.

The law's parameters come from its gains type: a dataclass whose fields are declared
with :func:`gain` (default, units, description, bound) is the plugin's ``gains_type``;
each field becomes a parameter declared on the node with those descriptors, and the
validated values build the gains object (``gains_type(**values)``, which may refuse
them). Every built-in law and baseline is written that way; a plugin may still give its
rows and ``make_gains`` by hand instead.

A plugin that cannot be loaded (its import fails, it is not a :class:`ControllerPlugin`,
its law declares no ``inputs``, two packages claim one name) does not stop the others:
it is kept with the reason, and asking for it raises :class:`PluginError` naming the
package and the reason.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import keyword
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass, field
from functools import cache
from typing import Any

import numpy as np

from flexlink_control.laws.protocol import INPUTS, Controller
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import ANY, POSITIVE, Bound, Param, PerJoint
from flexlink_sim.model.dynamics import ArmModel

__all__ = [
    "GROUP",
    "ControllerPlugin",
    "PluginError",
    "broken",
    "builtin",
    "gain",
    "get",
    "names",
    "parameters_of",
    "plugins",
]

#: the entry-point group a controller plugin is registered in
GROUP = "flexlink.controllers"
#: the distribution of the built-in laws
BUILTIN_PACKAGE = "flexlink_control"

LawFactory = Callable[[ArmModel, Any, Mapping[str, Any]], Controller]


class PluginError(ConfigurationError):
    """A controller plugin is unknown, cannot be loaded, or is malformed."""


_PARAM = "flexlink.parameter"  # the key of a gains field's parameter in its metadata


def _law_of_gains(law: type[Controller]) -> LawFactory:
    return lambda model, gains, values: law(gains)  # type: ignore[call-arg]


def gain(
    default: float | int | str | Sequence[float] | PerJoint,
    units: str,
    description: str,
    bound: Bound = POSITIVE,
    *,
    per_joint: bool = True,
    choices: Sequence[str] = (),
    field_default: Any = MISSING,
) -> Any:
    """A field of a gains dataclass that is a parameter of the node, settable at run time.

    Args:
        default: the parameter's default. Per joint: a value, the values of the first
            joints (the last one repeats for the others), or a :class:`PerJoint`. Else a
            float, an int (an integer parameter) or a str (a string parameter, one of
            ``choices``).
        units: e.g. ``"N m/rad"``; description: what ``ros2 param describe`` says.
        bound: the valid range of each number (default: positive); not used for a str.
        per_joint: a float list with one value per joint (``(n,)`` array in the gains),
            else a scalar.
        choices: the valid values of a str gain.
        field_default: the dataclass field's own default (the gains built in code may
            leave the field out); by default the field is required.
    """
    row: tuple[str, Any, str, str, Bound, tuple[str, ...]]
    if per_joint:
        if not isinstance(default, PerJoint):
            values = np.atleast_1d(np.asarray(default, dtype=float))
            default = PerJoint(tuple(float(v) for v in values))
        row = ("float_list", default, description, units, bound, ())
    elif isinstance(default, str):
        if default not in choices:
            raise PluginError(f"a str gain needs choices that hold its default {default!r}")
        row = ("str", default, description, units, ANY, tuple(choices))
    elif isinstance(default, int) and not isinstance(default, bool):
        row = ("int", default, description, units, bound, ())
    else:
        row = ("float", float(default), description, units, bound, ())  # type: ignore[arg-type]
    if field_default is MISSING:
        return field(metadata={_PARAM: row})
    return field(default=field_default, metadata={_PARAM: row})


def parameters_of(gains_type: type) -> tuple[Param, ...]:
    """The parameter rows of a gains dataclass whose fields are declared with :func:`gain`.

    Raises:
        PluginError: it is not a dataclass, or a field is not declared with :func:`gain`.
    """
    if not (isinstance(gains_type, type) and dataclasses.is_dataclass(gains_type)):
        raise PluginError(f"gains_type must be a dataclass, got {gains_type!r}")
    rows = []
    for f in dataclasses.fields(gains_type):
        if _PARAM not in f.metadata:
            raise PluginError(
                f"{gains_type.__name__}.{f.name} is not declared with flexlink_control.laws.plugins.gain()"
            )
        kind, default, text, units, bound, choices = f.metadata[_PARAM]
        length = "n" if kind == "float_list" else None
        rows.append(
            Param(f.name, kind, default, text, units, bound, choices=choices, length=length, dynamic=True)
        )
    return tuple(rows)


def _gains_of(gains_type: type) -> Callable[[Mapping[str, Any]], Any]:
    kinds = {f.name: f.metadata[_PARAM][0] for f in dataclasses.fields(gains_type)}

    convert: dict[str, Callable[[Any], Any]] = {
        "float_list": lambda v: np.array(v, dtype=float),
        "float": float,
        "int": int,
        "str": str,
    }

    def make(values: Mapping[str, Any]) -> Any:
        return gains_type(**{k: convert[kind](values[k]) for k, kind in kinds.items()})

    return make


@dataclass(frozen=True)
class ControllerPlugin:
    """What the suite needs to know about a control law.

    Attributes:
        name: what experiments, ``--controller`` and ``switch_controller.py`` call it (an
            identifier).
        law: the law's class; its ``inputs`` (a subset of ``state``, ``joints``,
            ``strain``: :mod:`flexlink_control.laws.protocol`) say what the node subscribes.
        gains_type: the law's gains, a dataclass of :func:`gain` fields: its fields are
            the law's parameters and it builds the gains (then leave out ``parameters``'
            gains and ``make_gains``).
        parameters: the law's own parameter rows (gains …), declared on the node with
            type, units, range and description, besides the rows every controller has
            (:data:`flexlink_control.node.spec.COMMON`); with ``gains_type``, rows
            besides its fields.
        make_gains: validated parameter values (by name) → the law's gains object; it
            raises a ``ConfigurationError`` (or ``ValueError``) for values it refuses.
            Default, with ``gains_type``: ``gains_type(**values)``.
        make_law: (model, gains, values) → a fresh law; default ``law(gains)``.
        gain_names: the rows that rebuild the gains when set at run time (default: the
            fields of ``gains_type``, else the dynamic rows of ``parameters`` that no
            ``setters`` entry takes).
        setters: dynamic rows that act on the running law without rebuilding its gains:
            row name → the name of the law's method that takes the new value (the force
            law: ``force_setpoint`` → ``set_force``).
        references: reference topics of the contract the host subscribes besides the
            law's inputs: topic → the name of the law's method that takes the message's
            value (the force law: ``force_reference`` → ``set_force_reference``, with
            the force vector [N]); a ``ValueError`` from it refuses the message.
        node: the node's default name (default ``<name>_controller``).
        module, cls: the node class that hosts the law (default: the generic host,
            :class:`flexlink_control.node.controller_node.PluginControllerNode`).
        strain_gauges: the row naming each joint's gauge, for a law with ``strain``.
    """

    name: str
    law: type[Controller]
    parameters: tuple[Param, ...] = ()
    make_gains: Callable[[Mapping[str, Any]], Any] | None = None
    gains_type: type | None = None
    make_law: LawFactory | None = None
    gain_names: frozenset[str] | None = None
    node: str = ""
    module: str = "flexlink_control.node.controller_node"
    cls: str = "PluginControllerNode"
    setters: Mapping[str, str] = field(default_factory=dict)
    references: Mapping[str, str] = field(default_factory=dict)
    strain_gauges: str = ""
    package: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or keyword.iskeyword(self.name):
            raise PluginError(f"name {self.name!r} is not an identifier")
        inputs = getattr(self.law, "inputs", None)
        if not isinstance(inputs, frozenset) or not inputs or not inputs <= set(INPUTS):
            raise PluginError(
                f"law {getattr(self.law, '__name__', self.law)!r} must declare inputs: a non-empty "
                f"frozenset of {', '.join(INPUTS)} (got {inputs!r})"
            )
        if not all(isinstance(p, Param) for p in self.parameters):
            raise PluginError("parameters must be flexlink_msgs_py.parameters.table.Param rows")
        if self.gains_type is not None:
            rows = parameters_of(self.gains_type)
            clash = {p.name for p in rows} & {p.name for p in self.parameters}
            if clash:
                raise PluginError(f"parameters {sorted(clash)} are fields of gains_type too")
            object.__setattr__(self, "parameters", rows + tuple(self.parameters))
            if self.make_gains is None:
                object.__setattr__(self, "make_gains", _gains_of(self.gains_type))
        if not callable(self.make_gains):
            raise PluginError("make_gains must be callable (or give gains_type)")
        if self.strain_gauges and "strain" not in inputs:
            raise PluginError("strain_gauges is for a law with the strain input")
        object.__setattr__(self, "node", self.node or f"{self.name}_controller")
        if self.make_law is None:
            object.__setattr__(self, "make_law", _law_of_gains(self.law))
        unknown = set(self.setters) - {p.name for p in self.parameters if p.dynamic}
        if unknown:
            raise PluginError(f"setters {sorted(unknown)} are not dynamic rows of the plugin")
        for method in (*self.setters.values(), *self.references.values()):
            if not callable(getattr(self.law, method, None)):
                raise PluginError(f"law {self.law.__name__} has no method {method!r}")
        if self.gain_names is None:
            if self.gains_type is not None:
                names_ = frozenset(f.name for f in dataclasses.fields(self.gains_type))
            else:
                names_ = frozenset(p.name for p in self.parameters if p.dynamic) - set(self.setters)
            object.__setattr__(self, "gain_names", names_)

    @property
    def subscribes(self) -> tuple[str, ...]:
        """Topics the host subscribes besides the law's inputs: the ``references``."""
        return tuple(self.references)

    @property
    def inputs(self) -> frozenset[str]:
        return frozenset(self.law.inputs)

    def build_law(self, model: ArmModel, values: Mapping[str, Any]) -> Controller:
        """The law for validated ``values``: gains first (the plugin checks them)."""
        assert self.make_law is not None
        return self.make_law(model, self.gains(values), values)

    def gains(self, values: Mapping[str, Any]) -> Any:
        """The gains object, a refusal said as the plugin's ``ConfigurationError``."""
        assert self.make_gains is not None
        try:
            return self.make_gains(values)
        except ConfigurationError:
            raise
        except (ValueError, TypeError) as exc:
            raise PluginError(f"controller {self.name!r} ({self.package}): bad gains: {exc}") from exc


@cache
def _load() -> tuple[dict[str, ControllerPlugin], dict[str, str]]:
    good: dict[str, ControllerPlugin] = {}
    bad: dict[str, str] = {}
    for entry in sorted(importlib.metadata.entry_points(group=GROUP), key=lambda e: e.name):
        package = entry.dist.name if entry.dist is not None else "an unknown package"
        where = f"controller plugin {entry.name!r} of package {package} ({entry.value})"
        if entry.name in good or entry.name in bad:
            bad[entry.name] = f"{where}: the name is registered twice"
            good.pop(entry.name, None)
            continue
        try:
            obj = entry.load()
            plugin = obj if isinstance(obj, ControllerPlugin) else obj() if callable(obj) else obj
            if not isinstance(plugin, ControllerPlugin):
                raise PluginError(f"is a {type(plugin).__name__}, not a ControllerPlugin")
            if plugin.name != entry.name:
                raise PluginError(f"is named {plugin.name!r}; the entry point must carry its name")
        except Exception as exc:  # a plugin's own bug must not take the suite down: kept, reported
            bad[entry.name] = f"{where} cannot be loaded: {type(exc).__name__}: {exc}"
            continue
        object.__setattr__(plugin, "package", package)
        good[entry.name] = plugin
    return good, bad


def plugins() -> dict[str, ControllerPlugin]:
    """Every controller that loaded, by name (sorted)."""
    return dict(_load()[0])


def broken() -> dict[str, str]:
    """Every registered controller that did not load, by name: the reason."""
    return dict(_load()[1])


def builtin() -> dict[str, ControllerPlugin]:
    """The suite's own controllers (what its docs, experiments and study cover)."""
    return {k: p for k, p in plugins().items() if p.package == BUILTIN_PACKAGE}


def names() -> tuple[str, ...]:
    return tuple(plugins())


def get(name: str) -> ControllerPlugin:
    """The plugin called ``name``.

    Raises:
        PluginError: it is unknown (the message lists the known ones) or did not load
            (the message names its package and the reason).
    """
    good, bad = _load()
    if not name:
        raise PluginError(f"parameter 'controller' is required: a controller plugin ({', '.join(good)})")
    if name in good:
        return good[name]
    if name in bad:
        raise PluginError(bad[name])
    raise PluginError(f"unknown controller {name!r} (registered: {', '.join(good) or 'none'})")
