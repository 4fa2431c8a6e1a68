"""Inverse-dynamics controller node (5.9–5.10) in front of the simulator or a real arm.

Subscribes the full state (``state_source: estimate`` → ``state_estimate``, ``truth`` →
``sim/true_state``) and ``joint_reference`` (overrides the ``setpoint`` parameter);
publishes ``effort_controller/commands``: exactly one command per new state stamp, in
both timing modes. Gains, set-point and saturation can be changed at run time; invalid
values are refused with a reason and the old ones kept.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from flexlink_msgs_py import convert, names, qos, topics
from flexlink_msgs_py.lockstep import MatchGate
from flexlink_msgs_py.ros_parameters import (
    ParameterError,
    as_float_list,
    as_int,
    as_str,
    declare,
    declare_mode,
)
from flexlink_msgs_py.runner import run_node
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.node_model import declare_model
from flexlink_sim.params import PresetError

from .inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque

__all__ = ["InverseDynamicsNode", "main"]

STATE_TOPICS = {"estimate": topics.STATE_ESTIMATE, "truth": topics.TRUE_STATE}


class InverseDynamicsNode(Node):
    def __init__(self, name: str = "inverse_dynamics_controller", **kwargs: object):
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        self.model = declare_model(self, "the model the controller believes in")
        n = self.model.n_links
        mode = declare_mode(self)
        source = as_str(
            "state_source", declare(self, "state_source", "truth", "estimate | truth"), tuple(STATE_TOPICS)
        )
        self.gains = InverseDynamicsGains(
            np.array(
                as_float_list(
                    "kp",
                    declare(
                        self,
                        "kp",
                        [10.5, 15.5][:n] + [10.0] * max(0, n - 2),
                        "K_p of (5.10)",
                        units="1/s^2",
                        read_only=False,
                    ),
                    n,
                    1e-12,
                )
            ),
            np.array(
                as_float_list(
                    "kd",
                    declare(
                        self,
                        "kd",
                        [10.9, 15.0][:n] + [10.0] * max(0, n - 2),
                        "K_d of (5.10)",
                        units="1/s",
                        read_only=False,
                    ),
                    n,
                    1e-12,
                )
            ),
        )
        self.setpoint = np.array(
            as_float_list(
                "setpoint",
                declare(
                    self,
                    "setpoint",
                    [0.0] * n,
                    "θ_d when no joint_reference is received",
                    units="rad",
                    read_only=False,
                ),
                n,
            )
        )
        self.max_effort = np.array(
            as_float_list(
                "max_effort",
                declare(
                    self,
                    "max_effort",
                    [100.0] * n,
                    "command saturation per joint",
                    units="N m",
                    read_only=False,
                ),
                n,
                1e-12,
            )
        )
        self.reference: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.joint_names = names.joint_names(n)
        self.coordinate_names = names.coordinate_names(self.model.params.modes_per_link)
        lockstep = mode == "lockstep"
        required = as_int(
            "lockstep_command_subscribers",
            declare(
                self,
                "lockstep_command_subscribers",
                1,
                "lockstep: matched subscribers the command topic needs before the first answer",
                int_range=(0, 100),
            ),
            0,
            100,
        )
        self.create_subscription(JointState, STATE_TOPICS[source], self.on_state, qos.state_qos(lockstep))
        self.create_subscription(JointTrajectory, topics.JOINT_REFERENCE, self.on_reference, qos.COMMAND_QOS)
        self.command_pub = self.create_publisher(
            Float64MultiArray, topics.EFFORT_COMMANDS, qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_QOS
        )
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        self.gate = MatchGate(self, [(self.command_pub, required if lockstep else 0)])
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.last_stamp: int | None = None
        self.counters = {"commands": 0, "rejected_states": 0, "rejected_references": 0, "saturated": 0}
        self.create_timer(1.0, self.on_status_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_state(self, msg: JointState) -> None:
        # lockstep: the answer waits until every command subscriber (simulator, recorder) is matched
        self.gate.call(self.answer, msg)

    def answer(self, msg: JointState) -> None:
        try:
            sample = convert.read_joint_state(msg, self.coordinate_names)
        except convert.ConversionError as exc:
            self.counters["rejected_states"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected state: {exc}")
            return
        if self.last_stamp is not None and sample.stamp_ns <= self.last_stamp:
            return  # one command per new state
        self.last_stamp = sample.stamp_ns
        n = self.model.n_links
        reference = self.reference or (self.setpoint, np.zeros(n), np.zeros(n))
        tau = inverse_dynamics_torque(self.model, sample.position, sample.velocity, *reference, self.gains)
        clipped = np.clip(tau, -self.max_effort, self.max_effort)
        if np.any(clipped != tau):
            self.counters["saturated"] += 1
        self.command_pub.publish(convert.effort_command(clipped))
        self.counters["commands"] += 1

    def on_reference(self, msg: JointTrajectory) -> None:
        try:
            self.reference = convert.read_joint_reference(msg, self.joint_names)
        except convert.ConversionError as exc:
            self.counters["rejected_references"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected joint_reference: {exc}")

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        n = self.model.n_links
        kp, kd = self.gains.kp, self.gains.kd
        setpoint, max_effort = self.setpoint, self.max_effort
        try:
            for p in params:
                if p.name == "kp":
                    kp = np.array(as_float_list("kp", p.value, n, 1e-12))
                elif p.name == "kd":
                    kd = np.array(as_float_list("kd", p.value, n, 1e-12))
                elif p.name == "setpoint":
                    setpoint = np.array(as_float_list("setpoint", p.value, n))
                elif p.name == "max_effort":
                    max_effort = np.array(as_float_list("max_effort", p.value, n, 1e-12))
            gains = InverseDynamicsGains(kp, kd)
        except (ParameterError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.gains, self.setpoint, self.max_effort = gains, setpoint, max_effort
        return SetParametersResult(successful=True)

    def publish_diagnostics(self, level: bytes, message: str) -> None:
        status = convert.diagnostic_status(self.get_fully_qualified_name(), level, message, self.counters)
        self.diag_pub.publish(convert.diagnostic_array(self.get_clock().now().nanoseconds, [status]))

    def on_status_timer(self) -> None:
        self.publish_diagnostics(convert.OK, "running" if self.counters["commands"] else "waiting for state")


def main(args: list[str] | None = None) -> int:
    return run_node(
        InverseDynamicsNode,
        "inverse_dynamics",
        (ParameterError, PresetError, ModeShapeError, ValueError),
        args=args,
    )


if __name__ == "__main__":
    raise SystemExit(main())
