"""The simulator node's parameters and topology, as data (pure: no ROS import).

:data:`PARAMETERS` is the node's one parameter table; :func:`sim_config` turns its
validated values into the core's :class:`~flexlink_sim.simulation.simulator.SimConfig`;
:func:`topology` says what the node subscribes and publishes. The node
(:mod:`flexlink_sim.node.simulator_node`), the launcher and ``docs/parameters.md`` all read
them from here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_msgs_py import topics
from flexlink_msgs_py.parameters.table import (
    LOCKED,
    MODE,
    NONNEGATIVE,
    POSITIVE,
    Bound,
    Param,
    ParameterError,
    ParamTable,
    topic_counts,
)
from flexlink_msgs_py.runtime.overload import MAX_MISSED_FRACTION, MIN_REAL_TIME_FACTOR
from flexlink_msgs_py.runtime.sources import INPUT_SOURCES
from flexlink_msgs_py.topology import Topology
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import ArmModel
from flexlink_sim.model.params import effort_beyond_limit
from flexlink_sim.model.validity import DEFLECTION_RATIO_BOUND, TIP_SLOPE_BOUND, ValidityBound
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig

__all__ = [
    "GAUGE_LINKS",
    "GAUGE_POSITIONS",
    "MAX_COMMAND_TIMEOUT",
    "PARAMETERS",
    "PRESET",
    "RATE_HZ",
    "check_envelope",
    "sim_config",
    "sizes",
    "start_requirements",
    "topology",
]

#: the longest watchdog a run may have [s]: a controller silent for longer is dead, and
#: an arm held on its last torque for a minute (60 s was the bound) is not commanded
MAX_COMMAND_TIMEOUT = 1.0


def _zeros(key: str) -> Any:
    return lambda s: [0.0] * s[key]


#: the ``preset`` parameter of every node that holds a model
PRESET = Param(
    "preset",
    "str",
    "deluca",
    "robot preset name (book, deluca, single) or robot file path; not given when the node is "
    "given a robot file's robot.* parameters with --params-file (both is an error)",
)

_DISTURBANCE = (
    ("constant", "constant part c", "N m", Bound()),
    ("amplitude", "cosine amplitude a", "N m", Bound()),
    ("frequency", "cosine frequency ω", "rad/s", Bound()),
    ("phase", "cosine phase φ", "rad", Bound()),
    ("noise_std", "Gaussian noise std, held per period", "N m", NONNEGATIVE),
)

#: where the strain gauges are: the simulator's and the estimator's (they must agree)
GAUGE_LINKS = Param(
    "gauge_links",
    "int_list",
    lambda s: list(range(s["n"])),
    "link (0-based) of each strain gauge (the estimator's must be the simulator's)",
    index_of="n",
    default_text="[0, 1, …, n−1]",
)
GAUGE_POSITIONS = Param(
    "gauge_positions",
    "float_list",
    _zeros("n"),
    "abscissa of each gauge along its link (0 = base)",
    "m",
    NONNEGATIVE,
    length="gauge_links",
    default_text="[0.0] × n",
)

#: the step rate of the simulator, and the measurement rate of the estimator (they agree)
RATE_HZ = Param(
    "rate_hz",
    "float",
    1000.0,
    "step rate (the simulator's; the estimator's equals it)",
    "Hz",
    Bound(1.0, 20000.0),
)

PARAMETERS = ParamTable(
    "simulator",
    (
        PRESET,
        MODE,
        RATE_HZ,
        Param(
            "integration_substeps",
            "int",
            SimConfig.substeps,
            "RK4 steps per control period",
            bound=Bound(1, 1000),
        ),
        Param(
            "duration",
            "float",
            0.0,
            "stop after this simulated time (0: run until shut down)",
            "s",
            NONNEGATIVE,
        ),
        Param(
            "initial_positions",
            "float_list",
            _zeros("n"),
            "initial joint angles θ(0)",
            "rad",
            length="n",
            default_text="[0.0] × n",
        ),
        Param(
            "initial_modes",
            "float_list",
            _zeros("modes"),
            "initial modal coordinates v(0)",
            "m",
            length="modes",
            default_text="[0.0] × modes",
        ),
        Param(
            "initial_velocities",
            "float_list",
            _zeros("n"),
            "initial joint rates",
            "rad/s",
            length="n",
            default_text="[0.0] × n",
        ),
        *(
            Param(
                f"disturbance_{key}",
                "float_list",
                _zeros("n"),
                f"joint disturbance {text}",
                units,
                bound,
                length="n",
                default_text="[0.0] × n",
            )
            for key, text, units, bound in _DISTURBANCE
        ),
        GAUGE_LINKS,
        GAUGE_POSITIONS,
        Param(
            "noise_position_std",
            "float_list",
            _zeros("n"),
            "measurement noise std of θ",
            "rad",
            NONNEGATIVE,
            length="n",
            default_text="[0.0] × n",
        ),
        Param(
            "noise_velocity_std",
            "float_list",
            _zeros("n"),
            "measurement noise std of θ̇",
            "rad/s",
            NONNEGATIVE,
            length="n",
            default_text="[0.0] × n",
        ),
        Param(
            "noise_strain_std",
            "float_list",
            _zeros("n"),
            "measurement noise std of each gauge's strain",
            "1/m",
            NONNEGATIVE,
            length="gauge_links",
            default_text="[0.0] × gauges",
        ),
        Param(
            "noise_strain_rate_std",
            "float_list",
            _zeros("n"),
            "measurement noise std of each gauge's strain rate",
            "1/(m s)",
            NONNEGATIVE,
            length="gauge_links",
            default_text="[0.0] × gauges",
        ),
        Param("contact_enabled", "bool", False, "compliant surface (5.47) on or off"),
        Param("contact_point", "float_list", (0.6, 0.0), "a point p_e of the surface", "m", length=2),
        Param(
            "contact_normal",
            "float_list",
            (1.0, 0.0),
            "inward normal η of the surface (normalised)",
            length=2,
        ),
        Param("contact_stiffness", "float", 1000.0, "surface stiffness K_e", "N/m", ContactSurface.STIFFNESS),
        Param("contact_damping", "float", 0.0, "surface damping B_e", "N s/m", ContactSurface.DAMPING),
        Param(
            "max_effort",
            "float_list",
            lambda s: [100.0] * s["n"],
            "actuator saturation per joint, at most the robot's actuator_limit (the safety "
            "envelope: fixed at launch)",
            "N m",
            POSITIVE,
            length="n",
            default_text="[100.0] × n",
        ),
        Param(
            "command_timeout",
            "float",
            0.05,
            "watchdog: zero torque after this command age (realtime; the safety envelope: fixed at launch)",
            "s",
            Bound(1e-4, MAX_COMMAND_TIMEOUT),
        ),
        Param(
            "lockstep_settle_s",
            "float",
            0.0,
            "lockstep: once every command publisher and subscriber is matched, wait this long "
            "before step 0, so the readers' side of discovery settles too (launch.py sets 2 s "
            "for an outside controller, which says nothing of its readers)",
            "s",
            Bound(0.0, 60.0),
        ),
        Param(
            "lockstep_resend_s",
            "float",
            1.0,
            "lockstep: re-send step k's messages while its answer has not come for this long "
            "(a sample can be lost to a subscriber while discovery settles); 0: never",
            "s",
            Bound(0.0, 60.0),
        ),
        Param(
            "max_abs_coordinate",
            "float",
            SimConfig.max_abs_coordinate,
            "divergence bound on |q_k|",
            bound=POSITIVE,
        ),
        Param("max_abs_rate", "float", SimConfig.max_abs_rate, "divergence bound on |q̇_k|", bound=POSITIVE),
        Param(
            "validity_max_tip_slope",
            "float",
            TIP_SLOPE_BOUND,
            "rad: a link-tip slope beyond this leaves the small-deflection model, a WARN on "
            "/diagnostics and a count (docs/model_validity.md); physical presets only",
            bound=Bound(0.0, math.pi / 2, lo_open=True),
        ),
        Param(
            "validity_max_deflection_ratio",
            "float",
            DEFLECTION_RATIO_BOUND,
            "a link-tip deflection beyond this fraction of the link's length leaves the "
            "small-deflection model (as validity_max_tip_slope)",
            bound=Bound(0.0, 1.0, lo_open=True),
        ),
        Param("seed", "int", SimConfig.seed, "seed of every noise source", bound=Bound(0, 2**63 - 1)),
        Param("frame_id", "str", "base_link", "frame of the arm's base"),
        Param(
            "marker_decimation",
            "int",
            0,
            "publish arm_marker every k steps; 0: about 30 Hz (a view needs no more, and each "
            "marker costs ~0.2 ms of the step)",
            bound=Bound(0, 100000),
        ),
        Param(
            "start_subscribers",
            "str_list",
            ("",),
            "'topic=count' subscribers each published topic needs before step 0, in both "
            "modes (a recorder's readers: the bag then holds step 0; scripts/launch.py derives "
            "them from the suite's topology)",
        ),
        Param(
            "wait_for_recorder",
            "bool",
            False,
            "step 0 waits for the recorder's 'ready' on recorder/status (each of its readers "
            "has matched the suite's publishers: the bag holds the run from step 0), in both "
            "modes; scripts/launch.py sets it when the recorder is a process of its own",
        ),
        Param(
            "lockstep_command_publishers",
            "int",
            1,
            "lockstep: matched command publishers, on joint_command and effort_controller/commands "
            "together (every controller of the suite), before step 0; an answer from a publisher "
            "not yet matched here would be dropped. In the real-time host, those outside it (its "
            "active controller counts as one); at least one in all",
            bound=Bound(0, 100),
        ),
        Param(
            "command_source",
            "str",
            "",
            "whose commands are applied (flexlink_sim.simulation.command_claim): handoff: the active "
            "controller of the hand-over (launch.py's suites); /ns/node: only that node "
            "(launch.py --external-node); "
            "'': the hand-over's active controller, else the first node to command",
        ),
        INPUT_SOURCES,
        LOCKED,
        Param(
            "overload_min_real_time_factor",
            "float",
            MIN_REAL_TIME_FACTOR,
            "real time: a second simulated slower than this is overloaded, a WARN on /diagnostics "
            "(20 ms lost a second; a healthy 1 kHz suite keeps 1.00)",
            bound=Bound(0.0, 1.0, lo_open=True),
        ),
        Param(
            "overload_max_missed_fraction",
            "float",
            MAX_MISSED_FRACTION,
            "real time: a second that misses more than this fraction of its periods is overloaded, "
            "a WARN on /diagnostics (1 %: 10 periods a second at 1 kHz)",
            bound=Bound(0.0, 1.0, hi_open=True),
        ),
        Param(
            "run_summary",
            "str",
            "",
            "a file the totals of the run are written to, as JSON, when it ends (launch.py reads "
            "it); '': none",
        ),
        Param(
            "progress_json",
            "bool",
            False,
            "print a JSON line to stdout with the progress every second and the totals at the end "
            "(flexlink_msgs_py.runtime.progress reads them)",
        ),
    ),
)


def sizes(model: ArmModel) -> dict[str, int]:
    """The sizes the table's lengths and defaults refer to."""
    return {"n": model.n_links, "modes": model.n_coordinates - model.n_links}


def sim_config(values: Mapping[str, Any], model: ArmModel) -> SimConfig:
    """The core's configuration from the validated parameter values."""
    gauges = tuple(zip(values["gauge_links"], values["gauge_positions"], strict=True))
    contact = None
    if values["contact_enabled"]:
        contact = ContactSurface(
            np.array(values["contact_point"]),
            np.array(values["contact_normal"]),
            values["contact_stiffness"],
            values["contact_damping"],
        )
    q0 = np.concatenate([values["initial_positions"], values["initial_modes"]])
    qd0 = np.concatenate([values["initial_velocities"], np.zeros(model.n_coordinates - model.n_links)])
    return SimConfig(
        dt=1.0 / values["rate_hz"],
        substeps=values["integration_substeps"],
        x0=np.concatenate([q0, qd0]),
        max_effort=np.array(values["max_effort"]),
        gauges=gauges,
        disturbance=Disturbance(**{key: np.array(values[f"disturbance_{key}"]) for key, *_ in _DISTURBANCE}),
        noise=MeasurementNoise(
            position=np.array(values["noise_position_std"]),
            velocity=np.array(values["noise_velocity_std"]),
            strain=np.array(values["noise_strain_std"]),
            strain_rate=np.array(values["noise_strain_rate_std"]),
        ),
        contact=contact,
        max_abs_coordinate=values["max_abs_coordinate"],
        max_abs_rate=values["max_abs_rate"],
        seed=values["seed"],
        validity=ValidityBound(values["validity_max_tip_slope"], values["validity_max_deflection_ratio"]),
    )


def check_envelope(values: Mapping[str, Any], model: ArmModel) -> None:
    """The safety envelope against the arm: ``max_effort`` within the robot's
    ``actuator_limit``.

    Raises:
        ParameterError: one line naming the parameter, the joints and the limits."""
    problem = effort_beyond_limit(values["max_effort"], model.params)
    if problem is not None:
        raise ParameterError(f"parameter 'max_effort': {problem}")


def start_requirements(entries: list[str]) -> dict[str, int]:
    """Parse ``["joint_states=2", "/clock=1"]`` (``start_subscribers``); only topics this
    node publishes."""
    return topic_counts(entries, topology({}).publishes, "start_subscribers")


def topology(values: Mapping[str, Any]) -> Topology:
    """What the simulator subscribes (both command topics: joint_command from the suite's
    controllers, effort_controller/commands from ros2_control-style senders, the
    controllers' controller_handoff statuses, which say who holds the command claim, and
    the recorder's recorder/status) and publishes; the same in every configuration."""
    del values
    return Topology(
        subscribes=(
            topics.JOINT_COMMAND,
            topics.EFFORT_COMMANDS,
            topics.CONTROLLER_HANDOFF,
            topics.RECORDER_STATUS,
        ),
        publishes=topics.SIMULATOR_TOPICS,
    )
