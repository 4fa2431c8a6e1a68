"""The controller nodes' parameters and topology, as data (pure: no ROS import).

Every controller node has the :data:`COMMON` rows (preset, mode, state source, set-point,
limits, the lockstep and hand-over settings), a read-only ``controller`` (its plugin's
name) and its law's own rows: the ``parameters`` of its
:class:`~flexlink_control.plugins.ControllerPlugin`. The four built-in laws are plugins
defined here (:data:`INVERSE_DYNAMICS`, :data:`ENERGY`, :data:`SLIDING_MODE`,
:data:`FORCE`) and registered through the entry-point group, as any other package's are.
A row marked dynamic is re-validated on every set and, for a gain, the law's gains are
rebuilt from the table (:func:`make_gains`). :func:`topology` says what a controller
subscribes and publishes: the inputs its law declares
(:attr:`~flexlink_control.interface.Controller.inputs`) and what its plugin adds.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_msgs_py import names, topics
from flexlink_msgs_py.commands import COMMAND_TOPICS
from flexlink_msgs_py.param_table import (
    MODE,
    NONNEGATIVE,
    POSITIVE,
    Bound,
    Kind,
    Param,
    ParameterError,
    ParamTable,
    PerJoint,
)
from flexlink_msgs_py.topology import Topology
from flexlink_sim.checks import gain_bound
from flexlink_sim.contact import ContactSurface
from flexlink_sim.modal import ModalAnalysisError, locked_joint_modes
from flexlink_sim.model import ArmModel
from flexlink_sim.simulator_spec import PRESET

from . import plugins
from .energy import EnergyController, EnergyGains
from .force import ForceController, ForceGains
from .interface import Reference
from .inverse_dynamics import InverseDynamicsController, InverseDynamicsGains
from .plugins import ControllerPlugin
from .shaping import SHAPERS, Shaper, design
from .sliding_mode import BOUNDARIES, SlidingModeController, SlidingModeGains
from .trajectory import ReferenceSchedule, Trajectory, TrajectoryError

__all__ = [
    "COMMON",
    "ENERGY",
    "FORCE",
    "INITIAL_STATES",
    "INVERSE_DYNAMICS",
    "KERNELS",
    "SLIDING_MODE",
    "make_gains",
    "table",
    "topology",
]

INITIAL_STATES = ("active", "inactive", "unconfigured")

#: the model's compiled kernels a controller warms at start-up (the laws use these)
KERNELS = ("mass_matrix_and_bias", "joint_dynamics", "tip")

COMMON = ParamTable(
    "controller",
    (
        PRESET,
        MODE,
        Param(
            "state_source",
            "str",
            "truth",
            "where the full state comes from: estimate (state_estimate) or truth (sim/true_state)",
            choices=tuple(topics.STATE_SOURCES),
        ),
        Param(
            "setpoint",
            "float_list",
            PerJoint((0.0,)),
            "θ_d when no joint_reference is received; a change is a step from the newest input's time",
            "rad",
            length="n",
            dynamic=True,
        ),
        Param(
            "shaper",
            "str",
            "",
            "input shaper in front of the law, on every reference (set-point steps and "
            "joint_reference trajectories): zv, zvd, zvdd, or '' for none (flexlink_control.shaping)",
            choices=("", *SHAPERS),
        ),
        Param(
            "move_duration",
            "float",
            0.0,
            "> 0: the set-point is reached by a rest-to-rest quintic this long, from the joint "
            "angles measured at the first answer (and each set-point change is such a move); "
            "0: steps",
            "s",
            Bound(0.0, 3600.0),
        ),
        Param(
            "waypoint_times",
            "float_list",
            [],
            "a move given as waypoints (instead of move_duration): their times after move_start, "
            "strictly increasing; linear between them, from the angles measured at the first answer",
            "s",
        ),
        Param(
            "waypoint_positions",
            "float_list",
            [],
            "the waypoints' joint angles, point after point (n per point, as many points as waypoint_times)",
            "rad",
        ),
        Param(
            "move_start",
            "float",
            0.0,
            "the earliest time the first move (or shaped step) starts, on the controller's clock",
            "s",
            NONNEGATIVE,
        ),
        Param(
            "shaper_modes",
            "int",
            1,
            "how many of the arm's lowest modes the shaper cancels: the modes with the joints "
            "locked at the set-point, from the model (flexlink_sim.modal)",
            bound=Bound(1, 16),
        ),
        Param(
            "max_effort",
            "float_list",
            PerJoint((100.0,)),
            "command saturation per joint",
            "N m",
            POSITIVE,
            length="n",
            dynamic=True,
        ),
        Param(
            "command_topic",
            "str",
            topics.JOINT_COMMAND,
            "where the torques go: joint_command (JointState, stamped with the state answered: "
            "what the flexlink simulator times exactly) or effort_controller/commands "
            "(Float64MultiArray, unstamped: a ros2_control JointGroupEffortController)",
            choices=COMMAND_TOPICS,
        ),
        Param(
            "lockstep_command_subscribers",
            "int",
            1,
            "lockstep: matched subscribers the command topic needs before the first answer",
            bound=Bound(0, 100),
        ),
        Param("initial_state", "str", "active", "lifecycle state reached at start", choices=INITIAL_STATES),
        Param(
            "handoff_timeout",
            "float",
            lambda s: 2.0 if s["lockstep"] else 0.005,
            "on activation, how long to wait for an active controller to stop "
            "(lockstep 2 s: no step may be answered twice; real time 5 ms: the commands must flow)",
            "s",
            Bound(0.0, 60.0),
            default_text="2.0 (lockstep), 0.005 (real time)",
        ),
    ),
)


def _gain(
    name: str, default: PerJoint, text: str, units: str, nonnegative: frozenset[str] = frozenset()
) -> Param:
    """A per-joint gain, held to the bound its law's gains class holds it to."""
    bound = gain_bound(name, nonnegative)
    return Param(name, "float_list", default, text, units, bound, length="n", dynamic=True)


def _scalar(cls: Any, name: str, kind: Kind, text: str, units: str = "") -> Param:
    """A scalar of a law's gains class ``cls``: its default and bound are the class's."""
    return Param(name, kind, getattr(cls, name), text, units, cls.SCALAR_BOUNDS[name], dynamic=True)


def _vector(values: Mapping[str, Any], name: str) -> Any:
    return np.array(values[name])


INVERSE_DYNAMICS = ControllerPlugin(
    name="inverse_dynamics",
    law=InverseDynamicsController,
    parameters=(
        _gain("kp", PerJoint((10.5, 15.5), 10.0), "K_p of (5.10)", "1/s^2"),
        _gain("kd", PerJoint((10.9, 15.0), 10.0), "K_d of (5.10)", "1/s"),
    ),
    make_gains=lambda v: InverseDynamicsGains(_vector(v, "kp"), _vector(v, "kd")),
    module="flexlink_control.inverse_dynamics_node",
    cls="InverseDynamicsNode",
)

ENERGY = ControllerPlugin(
    name="energy",
    law=EnergyController,
    parameters=(
        _gain("kp", PerJoint((1.9, 5.6), 1.0), "K_p of (5.23)", "N m/rad"),
        _gain("kd", PerJoint((7.2, 23.3), 1.0), "K_d of (5.23)", "N m s/rad"),
        _gain("ki", PerJoint((0.1,)), "K_i of (5.23)", "N m^3/rad"),
        Param(
            "strain_gauges",
            "str_list",
            lambda s: names.gauge_names(range(s["n"])),
            "strain gauge used for each joint (names on the strain topic)",
            length="n",
            default_text="[link1_gauge0, link2_gauge0, …]",
        ),
    ),
    make_gains=lambda v: EnergyGains(_vector(v, "kp"), _vector(v, "kd"), _vector(v, "ki")),
    module="flexlink_control.energy_node",
    cls="EnergyNode",
    strain_gauges="strain_gauges",
)

SLIDING_MODE = ControllerPlugin(
    name="sliding_mode",
    law=SlidingModeController,
    parameters=(
        _gain("lam", PerJoint((2.0,)), "Λ of the surfaces s = ė + Λ e (5.69)", "1/s"),
        _gain("eta", PerJoint((1.0,)), "η of the reaching condition (5.70)", "rad/s^2"),
        _gain(
            "delta_f",
            PerJoint((0.0,)),
            "ΔF, bound on |f − f̂| (5.77)",
            "rad/s^2",
            SlidingModeGains.NONNEGATIVE_GAINS,
        ),
        Param("boundary", "str", "sat", "switching function", choices=BOUNDARIES, dynamic=True),
        _scalar(SlidingModeGains, "phi", "float", "boundary-layer width φ (sat, tanh)", "rad/s"),
    ),
    make_gains=lambda v: SlidingModeGains(
        _vector(v, "lam"), _vector(v, "eta"), _vector(v, "delta_f"), boundary=v["boundary"], phi=v["phi"]
    ),
    module="flexlink_control.sliding_mode_node",
    cls="SlidingModeNode",
)

FORCE = ControllerPlugin(
    name="force",
    law=ForceController,
    parameters=(
        _gain("k1", PerJoint((2.0, 0.5), 1.0), "K_1 of (5.57)", "N m/rad"),
        _gain("k2", PerJoint((0.5, 0.05), 0.1), "K_2 of (5.57), as −K_2 θ̇", "N m s/rad"),
        _scalar(ForceGains, "ik_gain", "float", "K_P of the inverse kinematics (5.58)", "1/(m^2 s)"),
        _scalar(ForceGains, "ik_iterations", "int", "inverse-kinematics iterations per sample"),
        _scalar(ForceGains, "approach_speed", "float", "speed of the approach to the surface", "m/s"),
        _scalar(ForceGains, "contact_tolerance", "float", "distance that counts as contact", "m"),
        Param(
            "force_setpoint",
            "float",
            0.5,
            "desired normal force F_d (force_reference overrides it)",
            "N",
            NONNEGATIVE,
            dynamic=True,
        ),
        Param(
            "contact_point",
            "float_list",
            (0.6, 0.0),
            "a point p_e of the surface (the simulator's)",
            "m",
            length=2,
        ),
        Param("contact_normal", "float_list", (1.0, 0.0), "inward normal η of the surface", length=2),
        Param("contact_stiffness", "float", 1000.0, "surface stiffness K_e", "N/m", ContactSurface.STIFFNESS),
        Param(
            "contact_target",
            "float_list",
            (),
            "contact point on the surface; [] = the point nearest the tip at activation",
            "m",
        ),
        Param("rate_hz", "float", 1000.0, "sampling rate T_s⁻¹ of (5.58)", "Hz", Bound(1.0, 1e5)),
    ),
    make_gains=lambda v: ForceGains(
        _vector(v, "k1"),
        _vector(v, "k2"),
        ik_gain=v["ik_gain"],
        ik_iterations=v["ik_iterations"],
        approach_speed=v["approach_speed"],
        contact_tolerance=v["contact_tolerance"],
    ),
    gain_names=frozenset({"k1", "k2", "ik_gain", "ik_iterations", "approach_speed", "contact_tolerance"}),
    module="flexlink_control.force_node",
    cls="ForceNode",
    subscribes=(topics.FORCE_REFERENCE,),
)


def table(controller: str) -> ParamTable:
    """The whole table of one controller node (a registered plugin's name): the common
    rows, then its law's."""
    plugin = plugins.get(controller)
    return ParamTable(plugin.node, (*COMMON.params, _controller_row(plugin.name), *plugin.parameters))


def _controller_row(name: str) -> Param:
    return Param("controller", "str", name, "the controller plugin this node runs", choices=(name,))


def make_gains(controller: str, values: Mapping[str, Any]) -> Any:
    """The law's gains object from validated values (the law checks its own invariants
    and raises a ConfigurationError)."""
    return plugins.get(controller).gains(values)


def topology(controller: str, values: Mapping[str, Any], sim_time: bool = False) -> Topology:
    """What a controller node subscribes and publishes: its law's inputs (the state from
    ``state_source``), the references, the hand-over ledger of its peers and what its
    plugin adds; it publishes its ``command_topic``."""
    plugin = plugins.get(controller)
    inputs = plugin.inputs
    source = values.get("state_source", COMMON["state_source"].default)
    subscribes = []
    if "state" in inputs:
        subscribes.append(topics.STATE_SOURCES[source])
    if "joints" in inputs:
        subscribes.append(topics.JOINT_STATES)
    if "strain" in inputs:
        subscribes.append(topics.STRAIN)
    subscribes += [topics.JOINT_REFERENCE, topics.CONTROLLER_HANDOFF, *plugin.subscribes]
    command = values.get("command_topic", COMMON["command_topic"].default)
    publishes = (command, topics.CONTROLLER_HANDOFF, topics.DIAGNOSTICS)
    return Topology(tuple(subscribes), publishes, sim_time)


def shaper_for(model: ArmModel, values: Mapping[str, Any]) -> Shaper | None:
    """The ``shaper`` of a controller's parameters, designed from the arm's lowest
    ``shaper_modes`` modes with the joints locked at the ``setpoint``; None without one.

    Raises:
        ParameterError: the arm has fewer modes, or no stable ones, at that configuration.
    """
    if not values["shaper"]:
        return None
    try:
        modes = locked_joint_modes(model, np.array(values["setpoint"]))
    except ModalAnalysisError as exc:
        raise ParameterError(f"shaper: {exc}") from exc
    count = values["shaper_modes"]
    if len(modes.frequencies_hz) < count or not modes.stable:
        raise ParameterError(
            f"shaper: {count} modes wanted, the arm has {len(modes.frequencies_hz)} "
            f"({'stable' if modes.stable else 'not all stable'}) at the set-point"
        )
    pairs = list(zip(modes.frequencies_hz, modes.damping_ratios, strict=True))[:count]
    return design(values["shaper"], pairs)


def reference_schedule(model: ArmModel, values: Mapping[str, Any]) -> ReferenceSchedule:
    """What a controller follows: the set-point (or the waypoints), behind the shaper of its
    parameters.

    Raises:
        ParameterError: waypoints that do not fit (their count, or the trajectory's checks).
    """
    times, flat = values["waypoint_times"], values["waypoint_positions"]
    n = model.n_links
    waypoints = None
    if times or flat:
        if values["move_duration"] > 0.0:
            raise ParameterError("waypoint_times and move_duration: give one way of moving")
        if len(flat) != n * len(times):
            raise ParameterError(
                f"waypoint_positions needs {n} angles per waypoint ({n * len(times)}), got {len(flat)}"
            )
        try:
            waypoints = Trajectory.build(0.0, times, np.reshape(flat, (len(times), n)))
        except TrajectoryError as exc:
            raise ParameterError(f"waypoints: {exc}") from exc
    return ReferenceSchedule(
        Reference.setpoint(np.array(values["setpoint"])),
        shaper_for(model, values),
        values["move_duration"],
        values["move_start"],
        waypoints,
    )
