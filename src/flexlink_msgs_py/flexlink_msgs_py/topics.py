"""Topic names and types of the flexlink suite (docs/interface.md), relative so a namespace works."""

from __future__ import annotations

import importlib

__all__ = [
    "ARM_MARKER",
    "CLOCK",
    "CONTACT_WRENCH",
    "CONTROLLER_HANDOFF",
    "DIAGNOSTICS",
    "EFFORT_COMMANDS",
    "END_EFFECTOR",
    "FORCE_REFERENCE",
    "JOINT_COMMAND",
    "JOINT_REFERENCE",
    "JOINT_STATES",
    "RECORDER_STATUS",
    "RECORDER_STATUS_TYPE",
    "SIMULATOR_TOPICS",
    "STATE_COVARIANCE",
    "STATE_ESTIMATE",
    "STATE_SOURCES",
    "STRAIN",
    "TOPIC_TYPES",
    "TRUE_STATE",
    "VIBRATION_MODES",
    "message_class",
]

JOINT_STATES = "joint_states"
STRAIN = "strain"
TRUE_STATE = "sim/true_state"
END_EFFECTOR = "end_effector"
CONTACT_WRENCH = "contact_wrench"
ARM_MARKER = "arm_marker"
CLOCK = "/clock"
VIBRATION_MODES = "vibration_modes"
STATE_ESTIMATE = "state_estimate"
STATE_COVARIANCE = "state_covariance"
EFFORT_COMMANDS = "effort_controller/commands"
#: the stamped command: JointState, effort = torques, stamp = the state it answers
JOINT_COMMAND = "joint_command"
JOINT_REFERENCE = "joint_reference"
FORCE_REFERENCE = "force_reference"
DIAGNOSTICS = "/diagnostics"
#: latched status of each controller (name, active or not, the last state stamp it
#: answered): a controller activated next answers the stamps after that one
CONTROLLER_HANDOFF = "controller_handoff"

#: latched status of a recorder of its own process: level OK, message "ready", once each
#: of its readers has matched the publishers it was told to expect (its
#: ``ready_publishers``); the simulator's step 0 waits for it (``wait_for_recorder``).
#: Not recorded: the recorder's own report, not the run's.
RECORDER_STATUS = "recorder/status"
RECORDER_STATUS_TYPE = "diagnostic_msgs/msg/DiagnosticStatus"

#: where a controller's full state comes from, by its ``state_source`` parameter
STATE_SOURCES = {"estimate": STATE_ESTIMATE, "truth": TRUE_STATE}

#: what the simulator publishes
SIMULATOR_TOPICS = (
    JOINT_STATES,
    STRAIN,
    TRUE_STATE,
    END_EFFECTOR,
    CONTACT_WRENCH,
    ARM_MARKER,
    CLOCK,
    DIAGNOSTICS,
)

#: every topic of the interface and its ROS 2 type name
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES: "sensor_msgs/msg/JointState",
    STRAIN: "sensor_msgs/msg/JointState",
    TRUE_STATE: "sensor_msgs/msg/JointState",
    END_EFFECTOR: "geometry_msgs/msg/PointStamped",
    CONTACT_WRENCH: "geometry_msgs/msg/WrenchStamped",
    ARM_MARKER: "visualization_msgs/msg/Marker",
    CLOCK: "rosgraph_msgs/msg/Clock",
    VIBRATION_MODES: "sensor_msgs/msg/JointState",
    STATE_ESTIMATE: "sensor_msgs/msg/JointState",
    STATE_COVARIANCE: "std_msgs/msg/Float64MultiArray",
    EFFORT_COMMANDS: "std_msgs/msg/Float64MultiArray",
    JOINT_COMMAND: "sensor_msgs/msg/JointState",
    JOINT_REFERENCE: "trajectory_msgs/msg/JointTrajectory",
    FORCE_REFERENCE: "geometry_msgs/msg/WrenchStamped",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    CONTROLLER_HANDOFF: "diagnostic_msgs/msg/DiagnosticStatus",
}


def message_class(type_name: str) -> type:
    """The Python class of a ROS 2 type name such as ``sensor_msgs/msg/JointState``."""
    package, kind, name = type_name.split("/")
    cls: type = getattr(importlib.import_module(f"{package}.{kind}"), name)
    return cls
