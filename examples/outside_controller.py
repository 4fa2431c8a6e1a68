#!/usr/bin/env python3
"""A controller of your own, outside the suite: plain rclpy, standard messages only.

    .venv/bin/python examples/outside_controller.py [--lockstep] [--kp 1.9 0.3] [--kd 1.5 0.08]
        [--setpoint 0.2 0.3]

with the suite started by ``scripts/launch.py EXPERIMENT --controller external
[--lockstep]`` in the same ROS domain (launch.py starts no controller then, counts this
node in the lockstep start, and records "external" as the bag's controller).

The recipe (docs/writing_a_controller.md, docs/interface.md):

- subscribe ``joint_states`` (sensor_msgs/JointState: θ [rad] in ``position``, θ̇ [rad/s]
  in ``velocity``): best effort in real time (``qos_profile_sensor_data``; a reliable
  reader of the simulator's best-effort writer gets nothing), reliable in lockstep;
- answer every message with exactly one sensor_msgs/JointState on ``joint_command``:
  the same ``header.stamp`` (the state it answers: in lockstep the simulator waits for
  it before the next step), the joint names, ``effort`` = the torques [N·m]; optionally
  ``position``/``velocity`` = the θ_d, θ̇_d it followed (not applied: the report measures
  the tracking against them).

This one is an independent joint PD, τ = K_p (θ_d − θ) − K_d θ̇.
"""

from __future__ import annotations

import argparse

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState


class OutsidePD(Node):
    def __init__(self, kp: list[float], kd: list[float], setpoint: list[float], lockstep: bool):
        super().__init__("outside_pd")
        self.kp, self.kd, self.setpoint = np.array(kp), np.array(kd), np.array(setpoint)
        reliable = QoSProfile(
            depth=1000, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.pub = self.create_publisher(JointState, "joint_command", 10)
        state_qos = reliable if lockstep else qos_profile_sensor_data
        self.create_subscription(JointState, "joint_states", self.on_joint_states, state_qos)

    def on_joint_states(self, msg: JointState) -> None:
        theta, theta_dot = np.array(msg.position), np.array(msg.velocity)
        if theta.shape != self.setpoint.shape or theta_dot.shape != self.setpoint.shape:
            self.get_logger().warning(f"ignored joint_states with {theta.size} joints")
            return
        tau = self.kp * (self.setpoint - theta) - self.kd * theta_dot
        followed = {"position": self.setpoint.tolist(), "velocity": [0.0] * self.setpoint.size}
        self.pub.publish(JointState(header=msg.header, name=list(msg.name), effort=tau.tolist(), **followed))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lockstep", action="store_true", help="the suite runs in lockstep")
    parser.add_argument("--kp", type=float, nargs="+", default=[1.9, 0.3], help="N m/rad per joint")
    parser.add_argument("--kd", type=float, nargs="+", default=[1.5, 0.08], help="N m s/rad per joint")
    parser.add_argument("--setpoint", type=float, nargs="+", default=[0.2, 0.3], help="θ_d [rad]")
    args = parser.parse_args()
    rclpy.init()
    node = OutsidePD(args.kp, args.kd, args.setpoint, args.lockstep)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C: the normal end
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
