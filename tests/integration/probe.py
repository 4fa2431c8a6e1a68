"""A node that subscribes every simulator topic and both command topics, and keeps what
arrives; it can send commands as an outside ros2_control-style sender would
(``effort_controller/commands``)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import Marker

from flexlink_msgs_py import qos, topics

__all__ = ["Probe", "all_sim_topics"]


class Probe(Node):
    """Subscribes every simulator topic and keeps what arrives."""

    def __init__(self, lockstep: bool, **kwargs):
        super().__init__("probe", **kwargs)
        state = qos.state_qos(lockstep)
        self.got: dict[str, list] = {t: [] for t in topics.TOPIC_TYPES}
        for topic, kind, profile in [
            (topics.JOINT_STATES, JointState, state),
            (topics.STRAIN, JointState, state),
            (topics.TRUE_STATE, JointState, state),
            (topics.END_EFFECTOR, PointStamped, state),
            (topics.CONTACT_WRENCH, WrenchStamped, state),
            (topics.ARM_MARKER, Marker, qos.STATUS_QOS),
            (topics.CLOCK, Clock, qos.LOCKSTEP_QOS),
            (topics.DIAGNOSTICS, DiagnosticArray, qos.STATUS_QOS),
            (topics.EFFORT_COMMANDS, Float64MultiArray, qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS),
            (topics.JOINT_COMMAND, JointState, qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS),
        ]:
            self.create_subscription(kind, topic, lambda m, t=topic: self.got[t].append(m), profile)
        self.commands = self.create_publisher(
            Float64MultiArray, topics.EFFORT_COMMANDS, qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS
        )

    def statuses(self, name: str = "/simulator") -> list:
        return [s for a in self.got[topics.DIAGNOSTICS] for s in a.status if s.name == name]

    def last_effort(self) -> list[float] | None:
        """Effort of the newest joint_states, or None before the first one."""
        received = self.got[topics.JOINT_STATES]
        return list(received[-1].effort) if received else None


def all_sim_topics(count: int = 1) -> list[str]:
    """``start_subscribers`` entries: ``count`` subscribers on each topic the probe records."""
    return [f"{t}={count}" for t in topics.SIMULATOR_TOPICS if t != topics.DIAGNOSTICS]
