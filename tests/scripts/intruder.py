"""A node that fights the suite's controller: it answers every
joint_states message with its own torque on joint_command (the same stamp) and on
effort_controller/commands, as a forgotten test node or a second launcher would.

    python tests/scripts/intruder.py [--lockstep] [--answer-for SECONDS] [--until STAMP]

``--answer-for``: answer only the states stamped within SECONDS (simulated) of the first
one it answers, then stay silent (default: all of them); ``--until``: and none stamped
later than STAMP [s]. ``--subscribers N``: answer only
once each of its command writers has matched N readers (the simulator's, and the
recorder's if one runs), as the suite's own publishers wait: an answer sent before its
writer knew the simulator's reader never reached it (a CI run counted 801 of 802).
"""

from __future__ import annotations

import argparse
import math

import rclpy
from adversary import spin_until_stopped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from flexlink_msgs_py import qos, topics

TORQUE = [3.0, -3.0]


class Intruder(Node):
    def __init__(self, lockstep: bool, answer_for: float, subscribers: int = 1, until: float = math.inf):
        super().__init__("intruder")
        self.answer_for, self.until = answer_for, until
        self.subscribers = subscribers
        command_qos = qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS
        self.stamped = self.create_publisher(JointState, topics.JOINT_COMMAND, command_qos)
        self.effort = self.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, command_qos)
        self.create_subscription(
            JointState, topics.JOINT_STATES, self.on_joint_states, qos.state_qos(lockstep)
        )
        self.sent = 0
        self.first = self.last = math.nan  # stamps of the first and the last state answered [s]

    def on_joint_states(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        writers = (self.stamped, self.effort)
        if any(w.get_subscription_count() < self.subscribers for w in writers):
            return  # its answer would reach nobody yet: not an answer
        if stamp > self.until or (self.sent and stamp - self.first > self.answer_for):
            return
        self.first = stamp if not self.sent else self.first
        self.last = stamp
        self.stamped.publish(JointState(header=msg.header, name=list(msg.name), effort=TORQUE))
        self.effort.publish(Float64MultiArray(data=TORQUE))
        self.sent += 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lockstep", action="store_true")
    parser.add_argument("--answer-for", type=float, default=math.inf, metavar="SECONDS")
    parser.add_argument("--subscribers", type=int, default=1, metavar="N")
    parser.add_argument("--until", type=float, default=math.inf, metavar="STAMP")
    options = parser.parse_args()
    rclpy.init()
    node = Intruder(options.lockstep, options.answer_for, options.subscribers, options.until)
    return spin_until_stopped(
        node, lambda: f"intruder: answered {node.sent} states, stamped {node.first:.3f} to {node.last:.3f} s"
    )


if __name__ == "__main__":
    raise SystemExit(main())
