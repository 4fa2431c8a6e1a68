"""Parameter sweeps: one experiment, some of its parameters varied over a grid or a random
sample (pure: no ROS import). ``scripts/sweep.py`` is the command line.

An experiment file names what varies in a ``sweep:`` block beside its ``experiment:``
(launch.py ignores the block and runs the nominal experiment)::

    experiment: {...}                # as for launch.py
    sweep:
      grid:                          # every combination, the first key slowest
        controller.kp: [[1.9, 0.3], [3.8, 0.6]]
        robot.payload_mass: [0.05, 0.1, 0.2]
    # or
    sweep:
      random:
        samples: 16
        seed: 0
        uniform:                     # [low, high], each a number or a list of the value's length
          robot.link_flexural_rigidity: [[0.8, 0.8], [1.2, 1.2]]
          simulator.disturbance_amplitude: [0.0, 0.02]

A key is ``controller.P``, ``simulator.P``, ``estimator.P`` (a parameter of that node's
table), ``robot.K`` (a key of the arm's robot file: the point gets a robot file of its
own), ``contact.K``, or ``setpoint`` / ``rate_hz``. Every point is written as a complete
experiment file (``<out>/points/<name>.yaml``) and validated before anything runs: a
bad value names the sweep key and the point. The nominal experiment itself is not a
point unless the grid or the sample contains it.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from flexlink_control.suite.experiment import Experiment, ExperimentError, load_experiment
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_msgs_py.yaml_files import read_yaml
from flexlink_sim.model.params import PresetError, params_from_mapping, preset_mapping, robot_keys
from flexlink_sim.node.spec import sizes as simulator_sizes

__all__ = ["Point", "Sweep", "SweepError", "load_sweep", "write_points"]

_NODE_SECTIONS = ("controller", "simulator", "estimator")
_TOP = ("setpoint", "rate_hz")
_CONTACT = ("point", "normal", "stiffness", "damping")


class SweepError(ConfigurationError):
    """A sweep block, a key or a point's value is not valid (the message names it)."""


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its name and the value of every varied key."""

    name: str
    values: dict[str, Any]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the nominal experiment (file and document), the varied keys, the points."""

    source: Path
    experiment: Experiment
    document: dict[str, Any]
    keys: tuple[str, ...]
    kind: str  # "grid" or "random"
    points: tuple[Point, ...]


def _number_or_list(where: str, value: Any) -> Any:
    if isinstance(value, bool) or not isinstance(value, int | float | list):
        raise SweepError(f"{where}: expected a number or a list of numbers, got {value!r}")
    if isinstance(value, list) and not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        raise SweepError(f"{where}: expected a list of numbers, got {value!r}")
    return value


def _grid(where: str, block: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    if not isinstance(block, Mapping) or not block:
        raise SweepError(f"{where}: expected a mapping of key: [values, ...]")
    keys = tuple(str(k) for k in block)
    for key in keys:
        values = block[key]
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}.{key}: expected a non-empty list of values, got {values!r}")
    combos = itertools.product(*(block[k] for k in keys))
    return keys, [dict(zip(keys, c, strict=True)) for c in combos]


def _random(where: str, block: Any) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    if not isinstance(block, Mapping):
        raise SweepError(f"{where}: expected a mapping with samples, seed and uniform")
    unknown = sorted(set(block) - {"samples", "seed", "uniform"})
    if unknown:
        raise SweepError(f"{where}.{unknown[0]}: unknown key (known: samples, seed, uniform)")
    samples, seed = block.get("samples"), block.get("seed", 0)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise SweepError(f"{where}.samples: expected an integer >= 1, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"{where}.seed: expected an integer >= 0, got {seed!r}")
    uniform = block.get("uniform")
    if not isinstance(uniform, Mapping) or not uniform:
        raise SweepError(f"{where}.uniform: expected a mapping of key: [low, high]")
    keys = tuple(str(k) for k in uniform)
    bounds = {}
    for key in keys:
        pair = uniform[key]
        if not isinstance(pair, list) or len(pair) != 2:
            raise SweepError(f"{where}.uniform.{key}: expected [low, high], got {pair!r}")
        lo = np.asarray(_number_or_list(f"{where}.uniform.{key}[0]", pair[0]), dtype=float)
        hi = np.asarray(_number_or_list(f"{where}.uniform.{key}[1]", pair[1]), dtype=float)
        if lo.shape != hi.shape or not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(lo > hi):
            raise SweepError(f"{where}.uniform.{key}: need finite low <= high of one shape, got {pair!r}")
        bounds[key] = (lo, hi, isinstance(pair[0], list))
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(samples):  # key by key, point by point: adding a key keeps the others' draws
        point = {}
        for key in keys:
            lo, hi, is_list = bounds[key]
            value = rng.uniform(lo, hi)
            point[key] = [float(v) for v in value] if is_list else float(value)
        points.append(point)
    return keys, points


def _apply(doc: dict[str, Any], robot: dict[str, Any], key: str, value: Any) -> None:
    """Set ``key`` in the experiment mapping ``doc`` (or in ``robot``); the key was checked."""
    section, _, name = key.partition(".")
    if section == "robot":
        robot[name] = value
    elif section in (*_NODE_SECTIONS, "contact"):
        doc.setdefault(section, {})[name] = value
    else:
        doc[key] = value


def _check_key(where: str, key: str, exp: Experiment) -> None:
    from flexlink_control.suite.registry import CONTROLLERS, NODES

    section, dot, name = key.partition(".")
    if not dot and key in _TOP:
        return
    if section == "robot" and name in robot_keys():
        return
    if section == "contact" and name in _CONTACT:
        if not exp.contact:
            raise SweepError(f"{where}.{key}: the experiment has no contact surface to vary")
        return
    if section in _NODE_SECTIONS and name:
        node = CONTROLLERS[exp.controller["name"]] if section == "controller" else NODES[section]
        if name not in node.table:
            raise SweepError(f"{where}.{key}: the {section} ({node.node}) has no parameter {name!r}")
        return
    raise SweepError(
        f"{where}.{key}: not a sweep key (controller.P, simulator.P, estimator.P, robot.K, "
        f"contact.K, {', '.join(_TOP)})"
    )


def load_sweep(path: Path, name_width: int = 3) -> Sweep:
    """Read the experiment and its ``sweep:`` block; check every key (not yet the values:
    :func:`write_points` does, point by point)."""
    exp = load_experiment(path)
    doc = read_yaml(path)  # read once already, by load_experiment: valid
    where = f"{path}: sweep"
    block = doc.get("sweep")
    if not isinstance(block, Mapping):
        raise SweepError(f"{path}: no 'sweep:' block (what varies: grid or random)")
    kinds = [k for k in ("grid", "random") if k in block]
    unknown = sorted(set(block) - {"grid", "random"})
    if unknown:
        raise SweepError(f"{where}.{unknown[0]}: unknown key (known: grid, random)")
    if len(kinds) != 1:
        raise SweepError(f"{where}: give exactly one of grid or random")
    kind = kinds[0]
    keys, combos = (_grid if kind == "grid" else _random)(f"{where}.{kind}", block[kind])
    for key in keys:
        _check_key(f"{where}.{kind}", key, exp)
    width = max(name_width, len(str(len(combos) - 1)))
    points = tuple(Point(f"{exp.name}_{i:0{width}d}", values) for i, values in enumerate(combos))
    return Sweep(path, exp, dict(doc["experiment"]), keys, kind, points)


def _validate_node_values(sweep: Sweep, point: Point, robot_source: str) -> None:
    """The node parameters a point sets, by the nodes' own tables (sizes from its arm)."""
    from flexlink_control.suite.registry import CONTROLLERS, NODES
    from flexlink_sim.model.dynamics import build_model

    keys = [k for k in point.values if k.partition(".")[0] in _NODE_SECTIONS]
    if not keys:
        return
    try:
        model = build_model(params_from_mapping(*preset_mapping(robot_source)))
    except PresetError as exc:
        raise SweepError(f"{sweep.source}: point {point.name}: {exc}") from exc
    sizes = {**simulator_sizes(model), "lockstep": 1}
    for key in keys:
        section, _, name = key.partition(".")
        node = CONTROLLERS[sweep.experiment.controller["name"]] if section == "controller" else NODES[section]
        given = dict(getattr(sweep.experiment, section))
        known = {**node.table.defaults(sizes), **given}
        try:
            node.table[name].validate(point.values[key], sizes, known)
        except ParameterError as exc:
            raise SweepError(f"{sweep.source}: sweep key {key}, point {point.name}: {exc}") from exc


def write_points(sweep: Sweep, directory: Path) -> list[Path]:
    """Every point as an experiment file in ``directory`` (and a robot file beside it when
    ``robot.*`` varies), each validated as launch.py will read it; returns the files.

    Raises:
        SweepError: a point's value is refused (the key and the point are named).
    """
    import warnings

    from flexlink_sim.model.dynamics import NonPhysicalModelWarning

    directory.mkdir(parents=True, exist_ok=True)
    files = []
    base_robot, _ = preset_mapping(sweep.experiment.preset)
    for point in sweep.points:
        doc = copy.deepcopy(sweep.document)
        robot = copy.deepcopy(base_robot)
        for key, value in point.values.items():
            _apply(doc, robot, key, value)
        doc["name"] = point.name
        doc["description"] = f"{sweep.experiment.name}, sweep point: " + ", ".join(
            f"{k} = {v}" for k, v in point.values.items()
        )
        doc["preset"] = sweep.experiment.preset  # absolute (or a shipped name): the file moves
        if any(k.startswith("robot.") for k in point.values):
            robot["name"] = f"{robot.get('name', 'arm')}_{point.name}"
            robot_file = directory / f"{point.name}.robot.yaml"
            robot_file.write_text(
                yaml.safe_dump({"/**": {"ros__parameters": {"robot": robot}}}, sort_keys=False),
                encoding="utf-8",
            )
            doc["preset"] = str(robot_file)
        file = directory / f"{point.name}.yaml"
        file.write_text(yaml.safe_dump({"experiment": doc}, sort_keys=False), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)
            try:
                load_experiment(file)
            except ExperimentError as exc:
                raise SweepError(f"{sweep.source}: point {point.name} ({_describe(point)}): {exc}") from exc
            _validate_node_values(sweep, point, doc["preset"])
        files.append(file)
    return files


def _describe(point: Point) -> str:
    return ", ".join(f"{k} = {v}" for k, v in point.values.items())


def table_rows(keys: Sequence[str], points: Sequence[Point]) -> list[list[str]]:
    """The varied values of each point, as table cells."""

    def cell(v: Any) -> str:
        if isinstance(v, list):
            return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return [[p.name, *(cell(p.values[k]) for k in keys)] for p in points]
