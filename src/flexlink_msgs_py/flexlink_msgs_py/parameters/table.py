"""A node's parameters as one table (pure: no ROS import).

Each :class:`Param` row states a parameter once: name, type, default, units, valid
range or choices, length, whether it can be set at run time, and its description. The
same table drives the ROS descriptors (:mod:`flexlink_msgs_py.parameters.on_node`), the
validation at start and on every set, the topology the launcher derives, and the
parameter tables in ``docs/parameters.md`` (:func:`markdown`). No bound or default is
written anywhere else.

Lengths and defaults may depend on the arm: a :class:`Sizes` mapping (``n`` joints,
``modes`` modal coordinates …) is given when the table is read, and a length may also
name an earlier parameter whose list it matches (``gauge_positions`` has one entry per
``gauge_links`` entry).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass, field
from typing import Any, Literal

from flexlink_msgs_py.errors import ConfigurationError

__all__ = [
    "LOCKED",
    "LOCKED_REASON",
    "MODE",
    "MODES",
    "NONNEGATIVE",
    "POSITIVE",
    "Bound",
    "Kind",
    "Param",
    "ParamTable",
    "ParameterError",
    "PerJoint",
    "Sizes",
    "help_text",
    "markdown",
    "topic_counts",
]

Kind = Literal["float", "int", "bool", "str", "float_list", "int_list", "str_list"]
Sizes = Mapping[str, int]


class ParameterError(ConfigurationError):
    """A node parameter is missing, of the wrong type, or out of its range."""


@dataclass(frozen=True)
class Bound:
    """A closed, open or half-open interval of valid numbers."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below

    @property
    def text(self) -> str:
        """``> 0``, ``>= 0``, ``in [1, 20000]``, ``in [0, 1)``, or ``finite``."""
        lo_inf, hi_inf = math.isinf(self.lo), math.isinf(self.hi)
        if lo_inf and hi_inf:
            return "finite"
        if hi_inf:
            return f"{'>' if self.lo_open else '>='} {self.lo:g}"
        if lo_inf:
            return f"{'<' if self.hi_open else '<='} {self.hi:g}"
        return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"

    @property
    def closed_finite(self) -> tuple[float, float] | None:
        """(lo, hi) when both ends are finite and closed: what a ROS range can express."""
        if math.isinf(self.lo) or math.isinf(self.hi) or self.lo_open or self.hi_open:
            return None
        return self.lo, self.hi


POSITIVE = Bound(0.0, lo_open=True)
NONNEGATIVE = Bound(0.0)
ANY = Bound()


@dataclass(frozen=True)
class PerJoint:
    """A per-joint default: ``values`` for the first joints, ``rest`` for any beyond."""

    values: tuple[Any, ...]
    rest: Any = None

    def expand(self, n: int) -> list[Any]:
        rest = self.values[-1] if self.rest is None else self.rest
        return list(self.values[:n]) + [rest] * max(0, n - len(self.values))

    @property
    def text(self) -> str:
        if len(set(self.values)) == 1 and self.rest in (None, self.values[0]):
            return f"[{self.values[0]!r}] × n"
        tail = "" if self.rest is None else f", then {self.rest!r}"
        return f"{list(self.values)} (first joints{tail})"


@dataclass(frozen=True)
class Param:
    """One parameter of a node.

    Attributes:
        length: for lists: an int, a :class:`Sizes` key (``"n"``), or the name of an
            earlier list parameter whose length this one matches; None: any length.
        default: a value, a :class:`PerJoint`, or a callable of the sizes.
        bound: valid range of a number (of each entry of a number list).
        choices: valid values of a string (of each entry of a string list).
        dynamic: may be set while the node runs (``read_only`` false in its descriptor).
    """

    name: str
    kind: Kind
    default: Any
    description: str
    units: str = ""
    bound: Bound = ANY
    _: KW_ONLY
    choices: tuple[str, ...] = ()
    length: int | str | None = None
    dynamic: bool = False
    default_text: str = ""
    index_of: str = ""

    def bound_for(self, sizes: Sizes) -> Bound:
        """The bound, or for an index (``index_of``) the range 0 … sizes[index_of] − 1."""
        return Bound(0, sizes[self.index_of] - 1) if self.index_of else self.bound

    def default_value(self, sizes: Sizes) -> Any:
        if isinstance(self.default, PerJoint):
            return self.default.expand(sizes["n"])
        if callable(self.default):
            return self.default(sizes)
        return list(self.default) if isinstance(self.default, tuple) else self.default

    @property
    def constraint(self) -> str:
        """The constraint as a reader sees it (``ros2 param describe``, the docs)."""
        parts: list[str] = []
        is_list = self.kind.endswith("_list")
        if is_list and self.length is not None:
            parts.append(
                f"{self.length} entries"
                if isinstance(self.length, int)
                else {"n": "one per joint", "modes": "one per mode"}.get(
                    self.length, f"one per entry of {self.length}"
                )
            )
        each = "each " if is_list else ""
        if self.choices:
            parts.append(each + "one of " + " | ".join(self.choices))
        elif self.index_of:
            parts.append(f"{each}in [0, {self.index_of})")
        elif self.kind.startswith(("float", "int")):
            parts.append(each + self.bound.text)
        return ", ".join(parts)

    def validate(self, value: Any, sizes: Sizes, known: Mapping[str, Any] | None = None) -> Any:
        """``value`` converted to its Python type (float, int, bool, str or a list of them);
        :class:`ParameterError` naming the parameter otherwise."""
        if self.kind.endswith("_list"):
            if isinstance(value, str | bytes) or not isinstance(value, Sequence):
                raise ParameterError(f"parameter '{self.name}' must be a list, got {value!r}")
            want = self._length(sizes, known or {})
            if want is not None and len(value) != want:
                raise ParameterError(f"parameter '{self.name}' must have {want} entries, got {len(value)}")
            return [self._scalar(f"{self.name}[{i}]", v, sizes) for i, v in enumerate(value)]
        return self._scalar(self.name, value, sizes)

    def _length(self, sizes: Sizes, known: Mapping[str, Any]) -> int | None:
        if self.length is None or isinstance(self.length, int):
            return self.length
        if self.length in sizes:
            return sizes[self.length]
        return len(known[self.length])

    def _scalar(self, name: str, value: Any, sizes: Sizes) -> Any:
        kind = self.kind.removesuffix("_list")
        if kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"parameter '{name}' must be true or false, got {value!r}")
            return value
        if kind == "str":
            if not isinstance(value, str):
                raise ParameterError(f"parameter '{name}' must be a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ParameterError(
                    f"parameter '{name}' must be one of {', '.join(self.choices)}, got {value!r}"
                )
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"parameter '{name}' must be a number, got {value!r}")
        if kind == "int" and not isinstance(value, int):
            raise ParameterError(f"parameter '{name}' must be an integer, got {value!r}")
        bound = self.bound_for(sizes)
        if not bound.contains(float(value)):
            raise ParameterError(f"parameter '{name}' must be {bound.text}, got {value!r}")
        return int(value) if kind == "int" else float(value)


@dataclass(frozen=True)
class ParamTable:
    """The parameters of one node, in declaration order."""

    node: str
    params: tuple[Param, ...]
    _by_name: dict[str, Param] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name = {p.name: p for p in self.params}
        if len(by_name) != len(self.params):
            raise ValueError(f"{self.node}: a parameter is listed twice")
        object.__setattr__(self, "_by_name", by_name)

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params)

    def __getitem__(self, name: str) -> Param:
        return self._by_name[name]

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def select(self, *names: str) -> ParamTable:
        """The rows named, in table order (a node declares ``preset`` first: the arm's
        sizes come from it)."""
        return ParamTable(self.node, tuple(p for p in self.params if p.name in names))

    def without(self, *names: str) -> ParamTable:
        return ParamTable(self.node, tuple(p for p in self.params if p.name not in names))

    @property
    def dynamic(self) -> frozenset[str]:
        return frozenset(p.name for p in self.params if p.dynamic)

    def defaults(self, sizes: Sizes) -> dict[str, Any]:
        return {p.name: p.default_value(sizes) for p in self.params}

    def validate(self, values: Mapping[str, Any], sizes: Sizes) -> dict[str, Any]:
        """Every parameter, validated in table order (a length may name an earlier one)."""
        unknown = sorted(set(values) - set(self._by_name))
        if unknown:
            raise ParameterError(f"{self.node}: unknown parameter '{unknown[0]}'")
        out: dict[str, Any] = {}
        for p in self.params:
            raw = values[p.name] if p.name in values else p.default_value(sizes)
            out[p.name] = p.validate(raw, sizes, out)
        return out

    def validate_update(
        self, changes: Mapping[str, Any], current: Mapping[str, Any], sizes: Sizes
    ) -> dict[str, Any]:
        """The validated new values of ``changes`` (names of this table only), judged with
        the ``current`` values of the others; nothing is applied on an error."""
        merged = {**current, **changes}
        return {name: self[name].validate(changes[name], sizes, merged) for name in changes}


def markdown(tables: Iterable[ParamTable]) -> str:
    """The parameter tables for ``docs/parameters.md``, one section per node."""
    out: list[str] = []
    for table in tables:
        out += [
            f"## `{table.node}`",
            "",
            "| name | type | default | units | constraint | at run time | description |",
        ]
        out.append("|---|---|---|---|---|---|---|")
        for p in table:
            default = p.default_text or (
                p.default.text if isinstance(p.default, PerJoint) else f"`{p.default_value({'n': 2})!r}`"
            )
            units = p.units or ""
            cells = [
                f"`{p.name}`",
                p.kind.replace("_list", "[]"),
                default,
                units,
                p.constraint.replace("|", "\\|"),
                "yes" if p.dynamic else "",
                p.description.replace("|", "\\|"),
            ]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def help_text(program: str, table: ParamTable) -> str:
    """A node's ``--help``: how to give it parameters, then every parameter with its type,
    default, units, constraint and description (the rows of ``docs/parameters.md``)."""
    out = [
        f"usage: {program} [--help] [--ros-args -p NAME:=VALUE ... | --params-file FILE]",
        "",
        f"The {table.node} node's parameters (n: the arm's joints, from the preset; *: may be",
        "set while the node runs). A bad value is refused with the rule it breaks.",
        "",
    ]
    for p in table:
        default = p.default_text or (
            p.default.text if isinstance(p.default, PerJoint) else repr(p.default_value({"n": 2}))
        )
        kind = p.kind.replace("_list", "[]")
        units = f" [{p.units}]" if p.units else ""
        out.append(f"  {p.name}{'*' if p.dynamic else ''} ({kind}{units}) = {default}")
        if p.constraint:
            out.append(f"      {p.constraint}")
        out.append(f"      {p.description}")
    return "\n".join(out) + "\n"


#: the timing modes of docs/interface.md, Timing
MODES = ("realtime", "lockstep")
#: the ``mode`` parameter every flexlink node has (it selects timing and QoS)
MODE = Param("mode", "str", "realtime", "timing mode (selects timing and QoS)", choices=MODES)


def topic_counts(entries: Iterable[str], allowed: Iterable[str], parameter: str) -> dict[str, int]:
    """Parse ``["joint_states=2", "/clock=1"]`` (a ``str_list`` parameter named
    ``parameter``) into counts per topic; only topics of ``allowed``, empty entries skipped.

    Raises:
        ParameterError: an entry is not ``topic=count`` for an allowed topic.
    """
    known = set(allowed)
    counts: dict[str, int] = {}
    for entry in entries:
        if entry == "":
            continue
        topic, sep, count = entry.partition("=")
        if not sep or topic not in known or not count.isdigit():
            raise ParameterError(
                f"parameter '{parameter}': {entry!r} is not 'topic=count' for one of "
                f"{', '.join(sorted(known))}"
            )
        counts[topic] = int(count)
    return counts


#: ``launch.py --locked``: the parameter every node of the suite declares, read-only
LOCKED = Param(
    "locked",
    "bool",
    False,
    "a run nobody may steer (launch.py --locked): every parameter is read-only, and no "
    "lifecycle transition, switch or ~/reset is taken once the node has started",
)
#: why a locked node refuses a change
LOCKED_REASON = "the suite is locked (launch.py --locked): nothing may change while it runs"
