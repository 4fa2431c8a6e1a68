"""QoS profiles of the flexlink suite, defined once.

State-like data (joint_states, strain, estimates) is best effort, keep last, in real
time: a late sample is worthless and must not delay the next. Commands, and all traffic
in lockstep, are reliable: in lockstep a lost sample would stall the loop.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    "COMMAND_QOS",
    "COMMAND_WRITER_QOS",
    "HANDOFF_QOS",
    "LOCKSTEP_QOS",
    "RECORD_COMMAND_QOS",
    "RECORD_SENSOR_QOS",
    "SENSOR_QOS",
    "STATUS_QOS",
    "clock_qos",
    "marker_qos",
    "state_qos",
]

#: real-time state data
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: the recorder's reader of real-time state data: best effort (what the writers offer)
#: but KEEP_ALL, so a recorder that stalls for a moment still gets every sample that
#: reached it (KEEP_LAST(5) would keep the last 5 of a longer stall's states)
RECORD_SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    depth=1000,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
#: effort commands and references (both modes); the readers of commands in real time
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: a controller's command writer in real time: reliable, and a history of 1000 (1 s at
#: 1 kHz), so a reader that stalls for a moment (the recorder, a Python process on a busy
#: core) is repaired from it. A reliable KEEP_LAST writer drops its oldest unacknowledged
#: sample when the history is full: with a depth of 10 (20 ms at 500 Hz) a 240 s bag at
#: 500 Hz lacked 1 of 120 001 commands, idle and with a busy loop (docs/reliability.md).
#: KEEP_LAST never blocks the loop, as KEEP_ALL would once a reader stops acknowledging.
COMMAND_WRITER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: the recorder's reader of commands and references in real time: reliable, KEEP_ALL (as
#: :data:`RECORD_SENSOR_QOS` for the states): a recorder that stalls keeps every sample
#: its writer repaired, where KEEP_LAST(10) would drop the oldest of a longer stall
RECORD_COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: every topic in lockstep: reliable and KEEP_ALL. A reader may match a writer later than
#: the writer matched it (discovery is not symmetric); samples sent in between are
#: repaired from the writer's history, so the history must keep every unacknowledged
#: sample: with KEEP_LAST(100) a multi-process run lost its first ~140 steps.
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: /diagnostics, markers, /clock: reliable, shallow
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: controller_handoff: reliable and latched (transient local), so a controller activated
#: later still learns where the last one stopped. Depth 10, not 1: with KEEP_LAST(1) a
#: status published while the previous one was still unacknowledged (Fast DDS acks on its
#: heartbeat period) did not reach the readers at all in an in-process test.
HANDOFF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def marker_qos(lockstep: bool) -> QoSProfile:
    """QoS of arm_marker: reliable (what RViz subscribes with); in lockstep it is recorded
    data like the rest, so KEEP_ALL (a shallow history dropped markers under load)."""
    return LOCKSTEP_QOS if lockstep else STATUS_QOS


#: the simulator's /clock writer in real time: reliable, but KEEP_LAST, so a reader that
#: falls behind loses old clocks instead of blocking the loop. With KEEP_ALL a 20 kHz run
#: in one process blocked 100 ms a step on a full history (Fast DDS's max blocking time),
#: then failed ("cannot publish data").
REALTIME_CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def clock_qos(lockstep: bool) -> QoSProfile:
    """QoS of the simulator's /clock writer: every step's clock in lockstep, the newest
    ones in real time (:data:`REALTIME_CLOCK_QOS`)."""
    return LOCKSTEP_QOS if lockstep else REALTIME_CLOCK_QOS


def state_qos(lockstep: bool) -> QoSProfile:
    """QoS of state-like topics in a timing mode."""
    return LOCKSTEP_QOS if lockstep else SENSOR_QOS
