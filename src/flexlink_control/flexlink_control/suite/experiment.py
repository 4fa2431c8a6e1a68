"""The experiment file format (pure: no ROS import).

An experiment (``experiments/*.yaml``) is one run of a suite: a preset, a duration and
rate, a set-point and state source, the active controller with its gains, optional
``standby:`` controllers, an optional ``contact:`` surface (given to the simulator and to
the force controller alike), and any simulator or estimator parameter. :func:`load_experiment`
validates a file and names the key of every error (:class:`ExperimentError`, exit 2 in
the scripts). The suite wiring (:mod:`flexlink_control.suite.wiring`) turns an
:class:`Experiment` into each node's parameters.

    experiment:
      name: seed_5_2_5_1_inverse_dynamics
      preset: book
      duration: 30.0
      rate_hz: 1000.0            # default 1000
      state_source: truth        # truth | estimate, default truth
      setpoint: [1.0, 2.0]
      controller: {name: inverse_dynamics, kp: [0.2, 0.2], kd: [0.1, 0.1]}
      standby: [{name: sliding_mode}]
      contact: {point: [0.8, 0.0], normal: [1.0, 0.0], stiffness: 1000.0, damping: 0.0}
      simulator: {disturbance_amplitude: [0.3, 0.3]}
      estimator: {measurements: joints}
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexlink_control.laws import plugins
from flexlink_msgs_py import topics
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.yaml_files import YamlFileError, read_yaml
from flexlink_sim.model.params import PRESETS, PresetError, load_preset

__all__ = [
    "CONTACT_KEYS",
    "CONTROLLER_NAMES",
    "EXTERNAL",
    "Experiment",
    "ExperimentError",
    "load_experiment",
    "with_overrides",
]

#: every registered controller plugin's name (:mod:`flexlink_control.laws.plugins`)
CONTROLLER_NAMES = plugins.names()
#: the controller name of a suite commanded by a node of the user's own (no node is started
#: for it; it subscribes ``joint_states`` and publishes ``joint_command``: docs/interface.md)
EXTERNAL = "external"
#: experiment ``contact:`` keys → the simulator's and the force controller's parameters
CONTACT_KEYS = {"point": "contact_point", "normal": "contact_normal", "stiffness": "contact_stiffness"}


class ExperimentError(ConfigurationError):
    """An experiment file is missing, malformed, or asks for something that does not exist."""


@dataclass(frozen=True)
class Experiment:
    """A validated experiment file. ``controller`` and each ``standby`` entry are a
    mapping with ``name`` (a controller of :data:`CONTROLLER_NAMES`) and that controller's
    parameters; ``simulator`` and ``estimator`` hold parameters of those nodes."""

    name: str
    preset: str
    duration: float
    rate_hz: float
    state_source: str
    setpoint: list[float]
    controller: dict[str, Any]
    standby: list[dict[str, Any]] = field(default_factory=list)
    contact: dict[str, Any] = field(default_factory=dict)
    simulator: dict[str, Any] = field(default_factory=dict)
    estimator: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    source: str = ""


_TOP_KEYS = {
    "name",
    "description",
    "preset",
    "duration",
    "rate_hz",
    "state_source",
    "setpoint",
    "controller",
    "standby",
    "contact",
    "simulator",
    "estimator",
}
_CONTACT_FIELDS = {"point", "normal", "stiffness", "damping"}
#: a type the experiment file's keys take, in the words of an error message
_KIND_WORDS: dict[Any, str] = {
    (int, float): "a number",
    str: "a string",
    list: "a list",
    Mapping: "a mapping",
}


def _preset(value: str, path: Path, where: str) -> str:
    """A shipped preset's name as given, or a robot file's absolute path: a relative one is
    relative to the experiment file, not to the current directory. The file is loaded once
    here, so a bad one is refused before any node starts."""
    if value in PRESETS:
        return value
    file = Path(value).expanduser()
    if not file.is_absolute():
        file = path.parent / file
    file = file.resolve()
    try:
        load_preset(file)
    except PresetError as exc:
        raise ExperimentError(f"{where}: experiment.preset: {exc}") from exc
    return str(file)


def load_experiment(path: Path) -> Experiment:
    """Read and validate an experiment file; errors name the key."""
    where = str(path)
    try:
        doc = read_yaml(path)
    except YamlFileError as exc:
        raise ExperimentError(str(exc)) from None
    if not isinstance(doc, Mapping) or not isinstance(doc.get("experiment"), Mapping):
        raise ExperimentError(f"{where}: not an experiment file: expected a top-level 'experiment:' mapping")
    e = doc["experiment"]
    unknown = sorted(set(e) - _TOP_KEYS)
    if unknown:
        raise ExperimentError(
            f"{where}: experiment.{unknown[0]}: unknown key (known: {', '.join(sorted(_TOP_KEYS))})"
        )

    def need(key: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
        if key not in e:
            if default is None:
                raise ExperimentError(f"{where}: experiment.{key}: missing")
            return default
        value = e[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ExperimentError(f"{where}: experiment.{key}: must be {_KIND_WORDS[kind]}, got {value!r}")
        return value

    duration = float(need("duration", (int, float)))
    rate = float(need("rate_hz", (int, float), 1000.0))
    if not duration > 0.0 or not rate > 0.0:
        raise ExperimentError(f"{where}: experiment.duration and rate_hz must be > 0")
    setpoint = need("setpoint", list)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in setpoint):
        raise ExperimentError(f"{where}: experiment.setpoint: expected a list of numbers, got {setpoint!r}")
    controller = _controller(where, "experiment.controller", need("controller", Mapping))
    standby_list = need("standby", list, [])
    standby = [_controller(where, f"experiment.standby[{i}]", c) for i, c in enumerate(standby_list)]
    loaded = [controller["name"], *[c["name"] for c in standby]]
    if len(set(loaded)) != len(loaded):
        raise ExperimentError(
            f"{where}: experiment.standby: each controller can be loaded once, got {loaded}"
        )
    contact = dict(need("contact", Mapping, {})) if "contact" in e else {}
    unknown = sorted(set(contact) - _CONTACT_FIELDS)
    if unknown:
        raise ExperimentError(
            f"{where}: experiment.contact.{unknown[0]}: unknown key "
            f"(known: {', '.join(sorted(_CONTACT_FIELDS))})"
        )
    if "force" in loaded and not contact:
        raise ExperimentError(f"{where}: experiment.contact: the force controller needs a contact surface")
    source = need("state_source", str, "truth")
    if source not in topics.STATE_SOURCES:
        raise ExperimentError(f"{where}: experiment.state_source: must be truth or estimate, got {source!r}")
    simulator = dict(need("simulator", Mapping, {})) if "simulator" in e else {}
    estimator = dict(need("estimator", Mapping, {})) if "estimator" in e else {}
    return Experiment(
        name=str(need("name", str)),
        preset=_preset(str(need("preset", str)), path, where),
        duration=duration,
        rate_hz=rate,
        state_source=source,
        setpoint=[float(v) for v in setpoint],
        controller=controller,
        standby=standby,
        contact=contact,
        simulator=simulator,
        estimator=estimator,
        description=str(e.get("description", "")),
        source=where,
    )


def _controller(where: str, key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ExperimentError(f"{where}: {key}: expected a mapping with a 'name', got {value!r}")
    if value.get("name") == EXTERNAL and key == "controller":
        if set(value) != {"name"}:
            raise ExperimentError(f"{where}: {key}: an external controller takes no parameters here")
        return dict(value)
    try:  # unknown, or a plugin that did not load: the reason, with its package
        plugins.get(str(value.get("name")))
    except plugins.PluginError as exc:
        raise ExperimentError(f"{where}: {key}.name: {exc}") from None
    source = value.get("state_source")
    if source is not None and source not in topics.STATE_SOURCES:
        raise ExperimentError(f"{where}: {key}.state_source: must be truth or estimate, got {source!r}")
    out = dict(value)
    for name, given in value.items():  # a file a law reads (policy_file): as the preset's robot file
        if str(name).endswith("_file") and isinstance(given, str) and given:
            file = Path(given).expanduser()
            out[name] = str(file if file.is_absolute() else (Path(where).parent / file).resolve())
    return out


def with_overrides(
    exp: Experiment,
    *,
    duration: float | None = None,
    controller: str | None = None,
    standby: list[str] | tuple[str, ...] = (),
    state_source: str | None = None,
) -> Experiment:
    """``exp`` with a command line's changes: another duration, another active controller
    (the experiment's gains belong to its controller; a standby entry keeps its own), more
    standby controllers, another state source.

    Raises:
        ExperimentError: a controller is not a registered plugin, or did not load (the
            reason, with its package); the force controller without a contact surface.
    """
    for name in [controller, *standby]:
        if name and name != EXTERNAL:
            try:
                plugins.get(name)
            except plugins.PluginError as exc:
                raise ExperimentError(str(exc)) from None
    changes: dict[str, Any] = {}
    if duration is not None:
        changes["duration"] = duration
    active_spec = exp.controller
    standby_specs = list(exp.standby)
    if controller and controller != exp.controller["name"]:
        given = {c["name"]: c for c in exp.standby}
        active_spec = given.get(controller, {"name": controller})
        standby_specs = [c for c in exp.standby if c["name"] != controller]
        changes.update(controller=active_spec, standby=standby_specs)
    for name in standby:
        if name != active_spec["name"] and name not in [c["name"] for c in standby_specs]:
            standby_specs.append({"name": name})
    if standby:
        changes["standby"] = standby_specs
    if active_spec["name"] == EXTERNAL and standby_specs:
        raise ExperimentError(
            f"{exp.source}: an external controller cannot be run with standby controllers "
            "(it does not take part in the hand-over); drop them or --standby"
        )
    if "force" in [active_spec["name"], *[c["name"] for c in standby_specs]] and not exp.contact:
        raise ExperimentError(f"{exp.source}: the force controller needs the experiment's 'contact' surface")
    if state_source:
        changes["state_source"] = state_source
    return dataclasses.replace(exp, **changes) if changes else exp
