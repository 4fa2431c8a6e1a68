"""A node that feeds the suite's nodes a world of its own, as an adversary on the domain
would (issue 32): for every state it hears on ``joint_states`` and ``state_estimate`` it
publishes a copy stamped 0.5 ms later with every position 0.5 rad off (stamps just ahead
of the real ones: without a pin, each node takes them as the newest), plus, once, one of
each stamped 2147483000 s (without a stamp bound, it silenced every node for good); and
hand-over statuses: ``/ghost`` active (the claim to nobody) and one that says it is the
suite's controller (a status for a node it is not).

    python tests/scripts/spoofer.py [--lockstep] [--controller /lqr_controller]

On SIGINT it prints how many it sent: ``spoofer: sent N states``.
"""

from __future__ import annotations

import argparse
import copy

import rclpy
from adversary import spin_until_stopped
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.codec.handoff_status import ControllerStatus

LEAD_NS = 500_000
FAR_FUTURE_S = 2_147_483_000
OFFSET_RAD = 0.5
SPOOFED = (topics.JOINT_STATES, topics.STATE_ESTIMATE)


class Spoofer(Node):
    def __init__(self, lockstep: bool, controller: str):
        super().__init__("spoofer")
        self.controller = controller
        profile = qos.state_qos(lockstep)
        self.writers = {topic: self.create_publisher(JointState, topic, profile) for topic in SPOOFED}
        for topic in SPOOFED:
            self.create_subscription(JointState, topic, lambda m, t=topic: self.on_state(t, m), profile)
        self.handoff = self.create_publisher(DiagnosticStatus, topics.CONTROLLER_HANDOFF, qos.HANDOFF_QOS)
        self.sent = 0
        self.claimed = False
        self.far: set[str] = set()

    def on_state(self, topic: str, msg: JointState) -> None:
        if msg.header.frame_id == "spoofer":  # its own, heard back
            return
        fake = copy.deepcopy(msg)
        fake.header.frame_id = "spoofer"
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec + LEAD_NS
        fake.header.stamp.sec, fake.header.stamp.nanosec = divmod(ns, 10**9)
        fake.position = [p + OFFSET_RAD for p in msg.position]
        self.writers[topic].publish(fake)
        self.sent += 1
        if topic not in self.far:
            self.far.add(topic)
            future = copy.deepcopy(fake)
            future.header.stamp.sec, future.header.stamp.nanosec = FAR_FUTURE_S, 0
            self.writers[topic].publish(future)
        if not self.claimed:
            self.claimed = True
            for status in (
                ControllerStatus("/ghost", True, -1),
                ControllerStatus(self.controller, False, 0),
            ):
                self.handoff.publish(convert.controller_status(status))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lockstep", action="store_true")
    parser.add_argument("--controller", default="/lqr_controller", metavar="/NS/NODE")
    options = parser.parse_args()
    rclpy.init()
    node = Spoofer(options.lockstep, options.controller)
    return spin_until_stopped(node, lambda: f"spoofer: sent {node.sent} states")


if __name__ == "__main__":
    raise SystemExit(main())
