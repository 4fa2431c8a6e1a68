"""The controller node's parameters, topology and reference schedule, as data (pure).

Every controller has the :data:`COMMON` rows, a read-only ``controller`` (its plugin's
name) and the rows of its :class:`~flexlink_control.laws.plugins.ControllerPlugin`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_control.laws import plugins
from flexlink_control.laws.protocol import Reference
from flexlink_control.reference.shaping import SHAPERS, Shaper, design
from flexlink_control.reference.trajectory import ReferenceSchedule, Trajectory, TrajectoryError
from flexlink_msgs_py import topics
from flexlink_msgs_py.codec.command_topics import COMMAND_TOPICS
from flexlink_msgs_py.parameters.table import (
    LOCKED,
    MODE,
    NONNEGATIVE,
    POSITIVE,
    Bound,
    Param,
    ParameterError,
    ParamTable,
    PerJoint,
)
from flexlink_msgs_py.runtime.sources import INPUT_SOURCES
from flexlink_msgs_py.runtime.stamps import MAX_STAMP_LEAD
from flexlink_msgs_py.topology import Topology
from flexlink_sim.model.dynamics import ArmModel
from flexlink_sim.model.modal import ModalAnalysisError, locked_joint_modes
from flexlink_sim.node.spec import PRESET

__all__ = [
    "COMMON",
    "INITIAL_STATES",
    "KERNELS",
    "make_gains",
    "reference_schedule",
    "shaper_for",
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
            "joint_reference trajectories): zv, zvd, zvdd, or '' for none "
            "(flexlink_control.reference.shaping)",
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
            "locked at the set-point, from the model (flexlink_sim.model.modal)",
            bound=Bound(1, 16),
        ),
        Param(
            "max_effort",
            "float_list",
            PerJoint((100.0,)),
            "command saturation per joint, at most the robot's actuator_limit (the safety "
            "envelope: fixed at launch)",
            "N m",
            POSITIVE,
            length="n",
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
        MAX_STAMP_LEAD,
        INPUT_SOURCES,
        LOCKED,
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
