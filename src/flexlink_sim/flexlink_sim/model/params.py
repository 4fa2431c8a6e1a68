"""Robot parameters: typed dataclasses, loaded and validated from ROS 2 parameter YAML.

A preset file has the ``ros__parameters`` layout, so the same file can be handed to a
node with ``--ros-args --params-file``::

    /**:
      ros__parameters:
        robot:
          name: deluca
          model: assumed_modes
          link_length: [0.5, 0.5]
          ...

Only the ``robot.*`` keys are read here; other keys in the file belong to nodes. The
keys may be nested (as above) or dotted (``robot.link_length: [...]``), as ROS accepts
both. Every error names the offending key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.yaml_files import YamlFileError, read_yaml

__all__ = [
    "DEFAULT_ACTUATOR_LIMIT",
    "MAX_ACTUATOR_LIMIT",
    "MAX_MODES_PER_LINK",
    "PHYSICAL_BOUNDS",
    "PRESETS",
    "ConstantInertia",
    "LinkParams",
    "ModelKind",
    "PresetError",
    "RobotParams",
    "effort_beyond_limit",
    "load_preset",
    "params_from_mapping",
    "preset_mapping",
    "preset_path",
    "robot_keys",
]

FloatArray = NDArray[np.float64]

PRESETS = ("book", "deluca", "single")


class ModelKind(StrEnum):
    """Which model a preset asks for (a ``str``, so it compares equal to its YAML value)."""

    #: M(q) from the kinetic energy of the assumed-modes expansion (5.3, 5.4)
    ASSUMED_MODES = "assumed_modes"
    #: the published constant M, D, K of a case study (5.86); not derived from physics
    CONSTANT_INERTIA = "constant_inertia"


MODELS = tuple(kind.value for kind in ModelKind)
MODE_SHAPES = ("clamped_free", "clamped_mass")


class PresetError(ConfigurationError):
    """A preset or parameter file is missing, malformed or non-physical.

    Attributes:
        key: the parameter key at fault (``robot.link_length``), or ``None``.
        source: the file it came from, or ``None``.
    """

    def __init__(self, message: str, key: str | None = None, source: str | None = None):
        where = f"{source}: " if source else ""
        what = f"{key}: " if key else ""
        super().__init__(f"{where}{what}{message}")
        self.key = key
        self.source = source


@dataclass(frozen=True)
class LinkParams:
    """One flexible link.

    Attributes:
        length: L [m].
        n_modes: number of assumed modes.
        density: linear mass density ρ [kg/m] (``None``: not given, constant-inertia model).
        flexural_rigidity: EI [N·m²] (``None``: not given).
        damping_ratio: modal damping ratio ζ of every mode of the link [-].
    """

    length: float
    n_modes: int
    density: float | None = None
    flexural_rigidity: float | None = None
    damping_ratio: float = 0.0


@dataclass(frozen=True)
class ConstantInertia:
    """The constant matrices of a model given as published, e.g. the seed's (5.86).

    Attributes:
        inertia: M, shape ``(N, N)``, N = n_links + total modes.
        damping: D over the modal coordinates, shape ``(N_v, N_v)`` [N·s/m].
        stiffness: K over the modal coordinates, shape ``(N_v, N_v)`` [N/m].
    """

    inertia: FloatArray
    damping: FloatArray
    stiffness: FloatArray


@dataclass(frozen=True)
class RobotParams:
    """A planar n-link flexible arm.

    Attributes:
        name: preset name.
        model: :class:`ModelKind`: ``assumed_modes`` (M(q) from the kinetic energy) or
            ``constant_inertia``; ask :attr:`physical` rather than compare strings.
        mode_shapes: ``clamped_free`` or ``clamped_mass`` (tip load = all beyond the link).
        links: one entry per link, base first.
        hub_inertia: rotor/hub inertia of each joint about its axis [kg·m²], ``(n,)``.
        hub_mass: mass of each joint's hub [kg], ``(n,)``; hub 1 sits on the fixed base.
        payload_mass: tip payload mass [kg].
        payload_inertia: tip payload inertia about its centre [kg·m²].
        gravity: gravitational acceleration along −y of the base frame [m/s²]
            (0 for an arm moving in a horizontal plane).
        geometric_stiffness: the assumed-modes model keeps each link's axial
            foreshortening to second order in v, which adds the geometric (centrifugal)
            stiffness of the axial load (see :mod:`flexlink_sim.model.dynamics`); off is the
            linear-deformation model of De Luca & Siciliano.
        constant: the published matrices of a constant-inertia model.
        description: free text from the file.
        actuator_limit: the largest torque each joint's actuator can give [N·m], ``(n,)``
            (key ``actuator_limit``; :data:`DEFAULT_ACTUATOR_LIMIT` per joint when the file
            gives none). The simulator's and the controllers' ``max_effort`` may not exceed
            it: it is the top of the safety envelope fixed at launch.
    """

    name: str
    model: ModelKind
    mode_shapes: str
    links: tuple[LinkParams, ...]
    hub_inertia: tuple[float, ...]
    hub_mass: tuple[float, ...]
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    gravity: float = 0.0
    geometric_stiffness: bool = False
    constant: ConstantInertia | None = None
    description: str = ""
    actuator_limit: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not self.actuator_limit:
            object.__setattr__(self, "actuator_limit", (DEFAULT_ACTUATOR_LIMIT,) * len(self.links))

    @property
    def physical(self) -> bool:
        """True when M(q), F and K come from the arm's physics (the assumed-modes model);
        False for published constant matrices such as the book's (5.86)."""
        return self.model is ModelKind.ASSUMED_MODES

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def modes_per_link(self) -> tuple[int, ...]:
        return tuple(link.n_modes for link in self.links)

    @property
    def n_modes(self) -> int:
        return sum(self.modes_per_link)

    @property
    def n_coordinates(self) -> int:
        """N = n_links + total number of modes (size of q = [θ, v])."""
        return self.n_links + self.n_modes


#: a joint's actuator limit [N·m] when the robot file states none (the shipped presets do
#: not: their papers give no actuator), the saturation the suite has always defaulted to
DEFAULT_ACTUATOR_LIMIT = 100.0
#: the largest actuator limit a robot file may state [N·m]: beyond any arm this suite models
MAX_ACTUATOR_LIMIT = 1.0e4
#: the most assumed modes a link may have: the model's cost grows with their square, and
#: 200 per link asked numpy for 92 GiB
MAX_MODES_PER_LINK = 10
#: (lowest, highest) value of a robot key, inclusive: a lightweight arm of a laboratory or a
#: factory is well inside; beyond them the numbers stop being an arm (a link of 1e-300 m
#: divided by zero, one of 1e200 m overflowed, an EI of 1e300 put modes at 1e150 Hz)
PHYSICAL_BOUNDS: dict[str, tuple[float, float]] = {
    "link_length": (1e-3, 100.0),  # m
    "link_density": (1e-4, 1e5),  # kg/m
    "link_flexural_rigidity": (1e-6, 1e9),  # N m^2
    "hub_inertia": (0.0, 1e3),  # kg m^2
    "hub_mass": (0.0, 1e4),  # kg
    "payload_mass": (0.0, 1e4),  # kg
    "payload_inertia": (0.0, 1e3),  # kg m^2
    "gravity": (0.0, 100.0),  # m/s^2
}

_KEYS = {
    "name": "name of the preset",
    "description": "free text",
    "model": f"one of {MODELS}",
    "mode_shapes": f"one of {MODE_SHAPES}",
    "link_length": "per link, m",
    "modes_per_link": "per link, integer >= 1",
    "link_density": "per link, kg/m",
    "link_flexural_rigidity": "per link, N m^2",
    "modal_damping_ratio": "per link, in [0, 1)",
    "hub_inertia": "per joint, kg m^2",
    "hub_mass": "per joint, kg",
    "actuator_limit": (
        f"per joint, N m, > 0 and <= {MAX_ACTUATOR_LIMIT:g}: the largest torque the actuator gives "
        f"(default {DEFAULT_ACTUATOR_LIMIT:g}); max_effort may not exceed it"
    ),
    "payload_mass": "kg",
    "payload_inertia": "kg m^2",
    "gravity": "m/s^2 along -y",
    "geometric_stiffness": "true/false, assumed_modes only: centrifugal stiffening (needs gravity 0)",
    "inertia_matrix": "row-major N*N, constant_inertia only",
    "damping_matrix_diagonal": "per mode, constant_inertia only",
    "stiffness_matrix_diagonal": "per mode, constant_inertia only",
}


def effort_beyond_limit(max_effort: Sequence[float], params: RobotParams) -> str | None:
    """Why ``max_effort`` [N·m, one per joint] exceeds the arm's actuator limit (the top of
    the safety envelope), or None if every joint's is within it."""
    over = [
        f"joint {i + 1}: {m:g} > {lim:g}"
        for i, (m, lim) in enumerate(zip(max_effort, params.actuator_limit, strict=False))
        if m > lim
    ]
    if not over:
        return None
    return f"max_effort may not exceed the robot's actuator_limit ({'; '.join(over)} N m)"


def robot_keys() -> dict[str, str]:
    """Every key a ``robot:`` block may hold, with its meaning, units and valid range."""
    keys = dict(_KEYS)
    for key, (lo, hi) in PHYSICAL_BOUNDS.items():
        keys[key] += f", in [{lo:g}, {hi:g}]"
    keys["modes_per_link"] = f"per link, integer in [1, {MAX_MODES_PER_LINK}]"
    return keys


def preset_path(name: str) -> Path:
    """Path of a shipped preset file (``book``, ``deluca``, ``single``)."""
    if name not in PRESETS:
        raise PresetError(f"unknown preset {name!r}; shipped presets are {', '.join(PRESETS)}")
    return Path(str(resources.files("flexlink_sim") / "presets" / f"{name}.yaml"))


def load_preset(name_or_path: str | Path) -> RobotParams:
    """Load a shipped preset by name, or any parameter YAML file by path."""
    return params_from_mapping(*preset_mapping(name_or_path))


def preset_mapping(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    """The ``robot.*`` keys (without the prefix) of a shipped preset or a parameter file,
    unvalidated, and the file they came from."""
    text_name = str(name_or_path)
    path = preset_path(text_name) if text_name in PRESETS else Path(text_name)
    source = str(path)
    if not path.exists():
        raise PresetError(f"no such preset or file (shipped presets: {', '.join(PRESETS)})", source=source)
    try:
        document = read_yaml(path)
    except YamlFileError as exc:
        raise PresetError(exc.detail, source=source) from None
    return _robot_section(document, source), source


def _robot_section(document: Any, source: str) -> dict[str, Any]:
    if not isinstance(document, Mapping):
        raise PresetError("expected a mapping with a '/**: ros__parameters:' section", source=source)
    sections = [
        v["ros__parameters"]
        for v in document.values()
        if isinstance(v, Mapping) and isinstance(v.get("ros__parameters"), Mapping)
    ]
    if not sections:
        raise PresetError("no 'ros__parameters' section found", source=source)
    robot: dict[str, Any] = {}
    for section in sections:
        for key, value in section.items():
            if key == "robot":
                if not isinstance(value, Mapping):
                    raise PresetError("must be a mapping", key="robot", source=source)
                robot.update(value)
            elif isinstance(key, str) and key.startswith("robot."):
                robot[key[len("robot.") :]] = value
    if not robot:
        raise PresetError("no 'robot' parameters found", source=source)
    return robot


class _Reader:
    def __init__(self, values: Mapping[str, Any], source: str | None):
        self.values = values
        self.source = source
        unknown = sorted(set(values) - set(_KEYS))
        if unknown:
            raise PresetError(
                f"unknown key (known: {', '.join(sorted(_KEYS))})",
                key=f"robot.{unknown[0]}",
                source=source,
            )

    def error(self, key: str, message: str) -> PresetError:
        return PresetError(message, key=f"robot.{key}", source=self.source)

    def has(self, key: str) -> bool:
        return key in self.values

    def string(self, key: str, choices: tuple[str, ...] | None = None, default: str | None = None) -> str:
        if key not in self.values:
            if default is not None:
                return default
            raise self.error(key, "missing")
        value = self.values[key]
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def flag(self, key: str, default: bool) -> bool:
        if key not in self.values:
            return default
        value = self.values[key]
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def number(
        self,
        key: str,
        default: float | None = None,
        minimum: float = -math.inf,
        strict: bool = False,
        below: float = math.inf,
        maximum: float = math.inf,
    ) -> float:
        if key not in self.values:
            if default is None:
                raise self.error(key, "missing")
            return default
        return self._check_number(key, self.values[key], minimum, strict, below, maximum)

    def _check_number(
        self, key: str, value: Any, minimum: float, strict: bool, below: float, maximum: float = math.inf
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"must be a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise self.error(key, f"must be finite, got {value!r}")
        if (strict and x <= minimum) or x < minimum:
            raise self.error(key, f"must be {'>' if strict else '>='} {minimum:g}, got {x:g}")
        if x >= below:
            raise self.error(key, f"must be < {below:g}, got {x:g}")
        if x > maximum:
            raise self.error(key, f"must be <= {maximum:g}, got {x:g}")
        return x

    def numbers(
        self,
        key: str,
        length: int | None,
        minimum: float = -math.inf,
        strict: bool = False,
        below: float = math.inf,
        default: list[float] | None = None,
        maximum: float = math.inf,
    ) -> list[float]:
        if key not in self.values:
            if default is None:
                raise self.error(key, "missing")
            return default
        value = self.values[key]
        if not isinstance(value, list | tuple):
            raise self.error(key, f"must be a list, got {value!r}")
        if length is not None and len(value) != length:
            raise self.error(key, f"must have {length} entries, got {len(value)}")
        return [
            self._check_number(f"{key}[{i}]", v, minimum, strict, below, maximum) for i, v in enumerate(value)
        ]

    def integers(self, key: str) -> list[int]:
        value = self.values.get(key)
        if value is None:
            raise self.error(key, "missing")
        if not isinstance(value, list | tuple) or not value:
            raise self.error(key, f"must be a non-empty list of integers, got {value!r}")
        out = []
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise self.error(f"{key}[{i}]", f"must be an integer >= 1, got {v!r}")
            if v > MAX_MODES_PER_LINK:
                raise self.error(f"{key}[{i}]", f"must be <= {MAX_MODES_PER_LINK}, got {v!r}")
            out.append(int(v))
        return out


def params_from_mapping(
    values: Mapping[str, Any], source: str | None = None, default_name: str | None = None
) -> RobotParams:
    """Build validated :class:`RobotParams` from the ``robot.*`` keys (without the prefix).

    ``name`` defaults to ``default_name``, else the stem of the ``source`` file."""
    r = _Reader(values, source)
    model = ModelKind(r.string("model", MODELS))
    mode_shapes = r.string("mode_shapes", MODE_SHAPES)
    lengths = r.numbers(
        "link_length",
        None,
        minimum=PHYSICAL_BOUNDS["link_length"][0],
        maximum=PHYSICAL_BOUNDS["link_length"][1],
    )
    n = len(lengths)
    if n == 0:
        raise r.error("link_length", "needs at least one link")
    modes = r.integers("modes_per_link")
    if len(modes) != n:
        raise r.error("modes_per_link", f"must have {n} entries (one per link), got {len(modes)}")
    physical = model is ModelKind.ASSUMED_MODES
    if physical or r.has("link_density"):
        density: list[float | None] = list(
            r.numbers(
                "link_density",
                n,
                minimum=PHYSICAL_BOUNDS["link_density"][0],
                maximum=PHYSICAL_BOUNDS["link_density"][1],
            )
        )
    else:
        density = [None] * n
    if physical or r.has("link_flexural_rigidity"):
        rigidity: list[float | None] = list(
            r.numbers(
                "link_flexural_rigidity",
                n,
                minimum=PHYSICAL_BOUNDS["link_flexural_rigidity"][0],
                maximum=PHYSICAL_BOUNDS["link_flexural_rigidity"][1],
            )
        )
    else:
        rigidity = [None] * n
    zeta = r.numbers("modal_damping_ratio", n, minimum=0.0, below=1.0, default=[0.0] * n)
    links = tuple(
        LinkParams(
            length=lengths[i],
            n_modes=modes[i],
            density=density[i],
            flexural_rigidity=rigidity[i],
            damping_ratio=zeta[i],
        )
        for i in range(n)
    )
    hub_inertia = r.numbers(
        "hub_inertia",
        n,
        minimum=PHYSICAL_BOUNDS["hub_inertia"][0],
        maximum=PHYSICAL_BOUNDS["hub_inertia"][1],
        default=[0.0] * n,
    )
    hub_mass = r.numbers(
        "hub_mass",
        n,
        minimum=PHYSICAL_BOUNDS["hub_mass"][0],
        maximum=PHYSICAL_BOUNDS["hub_mass"][1],
        default=[0.0] * n,
    )
    limit = r.numbers(
        "actuator_limit",
        n,
        minimum=0.0,
        strict=True,
        default=[DEFAULT_ACTUATOR_LIMIT] * n,
        maximum=MAX_ACTUATOR_LIMIT,
    )
    payload_mass = r.number(
        "payload_mass",
        0.0,
        minimum=PHYSICAL_BOUNDS["payload_mass"][0],
        maximum=PHYSICAL_BOUNDS["payload_mass"][1],
    )
    payload_inertia = r.number(
        "payload_inertia",
        0.0,
        minimum=PHYSICAL_BOUNDS["payload_inertia"][0],
        maximum=PHYSICAL_BOUNDS["payload_inertia"][1],
    )
    gravity = r.number(
        "gravity", 0.0, minimum=PHYSICAL_BOUNDS["gravity"][0], maximum=PHYSICAL_BOUNDS["gravity"][1]
    )
    geometric = r.flag("geometric_stiffness", False)
    if geometric and not physical:
        raise r.error("geometric_stiffness", "only for model: assumed_modes")
    if geometric and gravity != 0.0:
        raise r.error("geometric_stiffness", "is not implemented with gravity (set gravity: 0)")
    n_coord = n + sum(modes)
    n_modes = sum(modes)
    constant = None
    if not physical:
        flat = r.numbers("inertia_matrix", n_coord * n_coord)
        inertia = np.asarray(flat).reshape(n_coord, n_coord)
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12):
            raise r.error("inertia_matrix", "must be symmetric")
        if abs(np.linalg.det(inertia)) < 1e-12 * max(1.0, float(np.abs(inertia).max())) ** n_coord:
            raise r.error("inertia_matrix", "is singular")
        d = r.numbers("damping_matrix_diagonal", n_modes, minimum=0.0)
        k = r.numbers("stiffness_matrix_diagonal", n_modes, minimum=0.0, strict=True)
        constant = ConstantInertia(inertia=inertia, damping=np.diag(d), stiffness=np.diag(k))
        if mode_shapes != "clamped_free":
            raise r.error("mode_shapes", "the constant-inertia model uses clamped_free mode shapes")
    else:
        for key in ("inertia_matrix", "damping_matrix_diagonal", "stiffness_matrix_diagonal"):
            if r.has(key):
                raise r.error(key, "only for model: constant_inertia")
    return RobotParams(
        name=r.string("name", default=default_name or (Path(source).stem if source else "custom")),
        model=model,
        mode_shapes=mode_shapes,
        links=links,
        hub_inertia=tuple(hub_inertia),
        hub_mass=tuple(hub_mass),
        payload_mass=payload_mass,
        payload_inertia=payload_inertia,
        gravity=gravity,
        geometric_stiffness=geometric,
        constant=constant,
        description=r.string("description", default=""),
        actuator_limit=tuple(limit),
    )
