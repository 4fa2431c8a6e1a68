#!/usr/bin/env python3
"""A controller of your own, outside the suite: plain rclpy, standard messages only.

    .venv/bin/python examples/outside_controller.py [--lockstep] [--domain-id 0] [--kp 1.9 0.3]
        [--kd 1.5 0.08] [--setpoint 0.2 0.3]

with the suite started by ``scripts/launch.py EXPERIMENT --controller external
[--lockstep]`` in the same ROS domain (``--domain-id``, as launch.py's; launch.py starts no
controller then, counts this node in the lockstep start, and records "external" as the
bag's controller). It exits by itself (status 0) once the suite's simulator has gone: the
run is over.

The recipe (docs/writing_a_controller.md, docs/interface.md):

- subscribe ``joint_states`` (sensor_msgs/JointState: θ [rad] in ``position``, θ̇ [rad/s]
  in ``velocity``) with the contract's QoS (docs/interface.md, spelled out below): best
  effort in real time (``qos_profile_sensor_data``; a reliable reader of the simulator's
  best-effort writer gets nothing), reliable and keep-all in lockstep;
- answer every message with exactly one sensor_msgs/JointState on ``joint_command``:
  the same ``header.stamp`` (the state it answers: in lockstep the simulator waits for
  it before the next step), the joint names, ``effort`` = the torques [N·m]; optionally
  ``position``/``velocity`` = the θ_d, θ̇_d it followed (not applied: the report measures
  the tracking against them). Publish it reliable, keep-all in lockstep (keep the last
  10 in real time, where only the newest matters): with keep-last 10 in lockstep a busy
  machine dropped 55 of 10 001 commands from the bag (a gap at 4.19–5.10 s).

This one is an independent joint PD, τ = K_p (θ_d − θ) − K_d θ̇.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState

#: docs/interface.md, "QoS": every topic in lockstep (flexlink_msgs_py.qos.LOCKSTEP_QOS)
LOCKSTEP = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
#: a command writer in real time (flexlink_msgs_py.qos.COMMAND_WRITER_QOS)
COMMANDS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


class OutsidePD(Node):
    def __init__(self, kp: list[float], kd: list[float], setpoint: list[float], lockstep: bool):
        super().__init__("outside_pd")
        self.kp, self.kd, self.setpoint = np.array(kp), np.array(kd), np.array(setpoint)
        self.pub = self.create_publisher(JointState, "joint_command", LOCKSTEP if lockstep else COMMANDS)
        state_qos = LOCKSTEP if lockstep else qos_profile_sensor_data
        self.states = self.create_subscription(JointState, "joint_states", self.on_joint_states, state_qos)
        self.simulator_seen = False
        self.done = False  # the simulator came and went: the run is over
        self.create_timer(0.2, self.on_graph_timer)

    def on_graph_timer(self) -> None:
        """Once the simulator's joint_states writer has been seen, its going away ends the run."""
        writers = self.count_publishers(self.states.topic_name)
        if writers and not self.simulator_seen:
            self.get_logger().info("the simulator is there: answering its states")
        self.simulator_seen = self.simulator_seen or writers > 0
        if self.simulator_seen and writers == 0:
            self.get_logger().info("the simulator has gone: the run is over")
            self.done = True

    def on_joint_states(self, msg: JointState) -> None:
        theta, theta_dot = np.array(msg.position), np.array(msg.velocity)
        if theta.shape != self.setpoint.shape or theta_dot.shape != self.setpoint.shape:
            self.get_logger().warning(f"ignored joint_states with {theta.size} joints")
            return
        tau = self.kp * (self.setpoint - theta) - self.kd * theta_dot
        followed = {"position": self.setpoint.tolist(), "velocity": [0.0] * self.setpoint.size}
        self.pub.publish(JointState(header=msg.header, name=list(msg.name), effort=tau.tolist(), **followed))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lockstep", action="store_true", help="the suite runs in lockstep")
    parser.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID of the suite (default: the environment's)"
    )
    parser.add_argument("--kp", type=float, nargs="+", default=[1.9, 0.3], help="N m/rad per joint")
    parser.add_argument("--kd", type=float, nargs="+", default=[1.5, 0.08], help="N m s/rad per joint")
    parser.add_argument("--setpoint", type=float, nargs="+", default=[0.2, 0.3], help="θ_d [rad]")
    args = parser.parse_args()
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error("--domain-id must be in [0, 232]")
    if not len(args.kp) == len(args.kd) == len(args.setpoint):
        parser.error("--kp, --kd and --setpoint need one value per joint each")
    rclpy.init(domain_id=args.domain_id)
    node = OutsidePD(args.kp, args.kd, args.setpoint, args.lockstep)
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C: the normal end
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
