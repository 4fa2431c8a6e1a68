"""Kalman estimator node: the vibration modes that no sensor measures.

Subscribes ``joint_states`` (θ, θ̇ and, as effort, the torque the simulator or the
drives actually applied over the last period, after saturation: the filter's input)
and, with ``measurements: joints+strain``, ``strain`` (:func:`estimator_spec.topology`).
Publishes, with the measurement's stamp, ``state_estimate`` (all coordinates),
``vibration_modes`` and ``state_covariance`` (all as bytes), and reports NIS, covariance trace, rejected
measurements and time jumps on ``/diagnostics``. One estimate per measurement step in
both timing modes; the joint and strain messages of one stamp are joined first
(:class:`~flexlink_msgs_py.runtime.stamp_join.StampJoin`). The JointState topics are read and
written as raw CDR (:mod:`flexlink_msgs_py.codec.cdr`).

A measurement that is not finite, mis-sized or misnamed is rejected and counted.
Duplicates, backwards stamps and gaps are :class:`~flexlink_estimation.node.stream.MeasurementStream`'s
to judge: a repeated stamp is answered with the last estimate again; a stamp going
backwards resets the filter (so does ``~/reset``); a gap of up to 100 periods is bridged
by as many predictions, a longer one resets. On sim time, a jump of ``/clock`` itself
(backwards, or forwards by more than 100 periods) resets the filter at once and drops
the half-joined measurements of the old time. A joint or strain message whose other
half never comes is dropped once 100 newer ones wait (``unpaired_dropped``). In real
time, a step that takes longer than the measurement period is an overrun: a WARN while
they exceed 1 % of a second's steps (:class:`~flexlink_msgs_py.runtime.overload.ComputeLoad`).

In the real-time host (``hosting``, :mod:`flexlink_msgs_py.runtime.hosting`) the node
subscribes to nothing over DDS: the host's loop hands it the simulator's messages, and
its estimates go to the controllers by a call before they go out on DDS.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterError
from flexlink_estimation.node import spec
from flexlink_estimation.node.ranges import Limit, RangeCheck
from flexlink_estimation.node.stream import Action, MeasurementStream
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.parameters.on_node import NodeParameters
from flexlink_msgs_py.parameters.table import LOCKED_REASON
from flexlink_msgs_py.runtime.clock_jumps import clock_publishers, describe_jump, watch_clock_jumps
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.lockstep_gate import MatchGate
from flexlink_msgs_py.runtime.overload import ComputeLoad
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_msgs_py.runtime.runner import run_node
from flexlink_msgs_py.runtime.sources import parse_sources
from flexlink_msgs_py.runtime.stamp_join import StampJoin
from flexlink_msgs_py.runtime.stamps import FutureStamps
from flexlink_sim.node.robot_parameters import FIRST, declare_model

__all__ = ["EstimatorNode", "main"]


class EstimatorNode(Node):
    def __init__(self, name: str = "estimator", hosting: Hosting | None = None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.hosting = hosting  # a node of the real-time host (flexlink_msgs_py.runtime.hosting)
        me = self.get_fully_qualified_name()
        self.emit = hosting.publisher(me) if hosting is not None else _publish
        if hosting is not None:
            hosting.join(me)
        self.model, mode, origin = declare_model(self, spec.PARAMETERS, kernels=("mass_matrix_and_bias",))
        self.lockstep = mode == "lockstep"
        self.params = NodeParameters(self, spec.PARAMETERS.without(*FIRST), {"n": self.model.n_links})
        values = self.params.values
        self.config = spec.filter_config(values)
        self.filter = ArmKalmanFilter(self.model, self.config)
        params = self.model.params
        self.joint_names = names.joint_names(self.model.n_links)
        self.coordinates = names.coordinate_names(params.modes_per_link)
        self.modes = names.mode_names(params.modes_per_link)
        self.gauge_names = names.gauge_names(values["gauge_links"])
        dist_names = [f"{j}_disturbance" for j in self.joint_names][: self.filter.n_dist]
        self.labels = names.state_names(params.modes_per_link) + dist_names
        io = spec.topology(values, self.get_parameter("use_sim_time").value)
        state = qos.state_qos(self.lockstep)
        self.read_joints = cdr.JointStateReader(self.joint_names, required=(True, True, True)).read
        self.read_strain = cdr.JointStateReader(self.gauge_names).read
        self.encode_estimate = cdr.JointStateEncoder(self.coordinates, carry=hosting is not None).encode
        self.encode_modes = cdr.JointStateEncoder(self.modes).encode
        cov_dims = convert.covariance_dims(self.labels)
        self.encode_covariance = cdr.Float64ArrayEncoder(cov_dims, len(self.labels) ** 2).encode
        self.use_strain = topics.STRAIN in io.subscribes
        # a measurement beyond these is refused, not used to restart the filter (before, a
        # joint_states of 1e308 restarted it on that, and the estimate was 1e308)
        self.joint_range = RangeCheck(
            self.joint_names,
            (
                Limit("position", "angle", values["max_abs_joint_angle"], "rad", "max_abs_joint_angle"),
                Limit("velocity", "rate", values["max_abs_joint_rate"], "rad/s", "max_abs_joint_rate"),
                Limit("effort", "torque", params.actuator_limit, "N m", "the robot's actuator_limit"),
            ),
        )
        if self.use_strain:
            # |C q| and |C q̇| at the simulator's divergence bounds, per gauge, times the
            # margin: not the validity bound (the arm may leave the small-deflection range,
            # and the simulator goes on; its strain is then real)
            row = np.abs(self.model.kinematics.strain_matrix(list(self.config.gauges))).sum(axis=1)
            reach = (values["max_abs_coordinate"], values["max_abs_joint_rate"])
            self.strain_bounds = tuple(STRAIN_MARGIN * row * r for r in reach)
            bound, rate_bound = self.strain_bounds
            self.strain_range = RangeCheck(
                self.gauge_names,
                (
                    Limit("position", "curvature", bound, "1/m", "the divergence bound's curvature"),
                    Limit("velocity", "curvature rate", rate_bound, "1/(m s)", "the divergence bound's rate"),
                ),
            )
        inputs = {topics.JOINT_STATES: self.on_joint_states, topics.STRAIN: self.on_strain}
        sources = parse_sources(values["input_sources"], io.subscribes)
        self.pinned = PinnedInputs(self, sources, lambda text: self.publish_diagnostics(convert.WARN, text))
        for topic, handler in list(inputs.items())[: 2 if self.use_strain else 1]:
            if hosting is None:
                callback = self.pinned.callback(topic, handler)
                self.create_subscription(JointState, topic, callback, state, raw=True)
            else:  # the host's loop hands us the simulator's message by a call
                hosting.subscribe(self.resolve_topic_name(topic), me, _hosted(handler))
        self.join: StampJoin[convert.JointSample] = StampJoin(
            ("joints", "strain") if self.use_strain else ("joints",), spec.MAX_BRIDGED_PERIODS
        )
        self.estimate_pub = self.create_publisher(JointState, topics.STATE_ESTIMATE, state)
        self.modes_pub = self.create_publisher(JointState, topics.VIBRATION_MODES, state)
        self.cov_pub = self.create_publisher(Float64MultiArray, topics.STATE_COVARIANCE, state)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        self.create_service(Trigger, "~/reset", self.on_reset)
        required, aux = (
            (values["lockstep_output_subscribers"], values["lockstep_aux_subscribers"])
            if self.lockstep
            else (0, 0)
        )
        self.gate = MatchGate(
            self, [(self.estimate_pub, required), (self.modes_pub, aux), (self.cov_pub, aux)]
        )
        self.stream = MeasurementStream(round(self.config.dt * 1e9), spec.MAX_BRIDGED_PERIODS)
        self.last_output: list[tuple[Any, Any]] = []  # lockstep: the last step's messages
        self.load = ComputeLoad()
        self.future_stamps = FutureStamps(values["max_stamp_lead"])
        self._counts = dict.fromkeys(
            (
                "estimates",
                "rejected_measurements",
                "gated",
                "resets",
                "filter_failures",
                "future_measurements",
            ),
            0,
        )
        window_s = spec.MAX_BRIDGED_PERIODS * self.config.dt
        self.clock_jumps = watch_clock_jumps(self, self.on_clock_jump, window_s)
        self.create_timer(1.0, self.on_status_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(origin)

    # -- inputs ---------------------------------------------------------------------
    def on_joint_states(self, data: bytes) -> None:
        try:
            sample = self.read_joints(data)
        except convert.ConversionError as exc:
            self.reject(f"joint_states: {exc}")
            return
        problem = self.joint_range.problem(sample)
        if problem is not None:
            self.reject(f"joint_states: {problem}")
            return
        self.offer("joints", sample)

    def on_strain(self, data: bytes) -> None:
        try:
            sample = self.read_strain(data)
        except convert.ConversionError as exc:
            self.reject(f"strain: {exc}")
            return
        problem = self.strain_range.problem(sample)
        if problem is not None:
            self.reject(f"strain: {problem}")
            return
        self.offer("strain", sample)

    def reject(self, reason: str) -> None:
        self._counts["rejected_measurements"] += 1
        self.publish_diagnostics(convert.WARN, f"rejected measurement: {reason}")

    def offer(self, kind: str, sample: convert.JointSample) -> None:
        ahead = self.future_stamps.ahead_s(sample.stamp_ns, self.get_clock().now().nanoseconds)
        if ahead is not None:  # not joined, not filtered: its estimate would silence the controllers
            self._counts["future_measurements"] += 1
            if self.future_stamps.warn_due(time.monotonic()):
                lead = self.params.values["max_stamp_lead"]
                self.publish_diagnostics(
                    convert.WARN,
                    f"rejected measurement: {kind} stamped {ahead:.6g} s ahead of this node's clock "
                    f"(max_stamp_lead {lead:g} s; {self.future_stamps.refused} so far)",
                )
            return
        joined = self.join.offer(kind, sample.stamp_ns, sample)
        if joined is not None:
            self.gate.call(self.step, joined["joints"], joined.get("strain"))

    # -- the filter step ----------------------------------------------------------------
    def step(self, joint: convert.JointSample, strain: convert.JointSample | None) -> None:
        started = time.perf_counter()
        decision = self.stream.classify(joint.stamp_ns)
        if decision.action is Action.DUPLICATE:
            if self.lockstep:  # the simulator re-sent a step nobody answered: so do we
                for pub, msg in self.last_output:
                    self.emit(pub, msg)
            return
        if decision.backwards:
            self.join.drop_far_from(joint.stamp_ns, self.stream.window_ns)
        if decision.jump is not None:
            self.publish_diagnostics(convert.WARN, decision.jump)
        try:
            if decision.action is Action.RESTART:
                self.restart(joint)
            else:
                assert joint.effort is not None
                for _ in range(decision.periods):
                    self.filter.predict(joint.effort)
            z = self.filter.measurement(
                joint.position,
                joint.velocity,
                strain.position if strain else None,
                strain.velocity if strain else None,
            )
            if not self.filter.update(z):
                self._counts["gated"] += 1
        except FilterError as exc:
            # never publish a broken estimate, and still answer this stamp (lockstep waits
            # for it): restart from the measured joints, modes at zero
            self._counts["filter_failures"] += 1
            self.publish_diagnostics(convert.ERROR, f"filter restarted from the measurement: {exc}")
            self.restart(joint)
        self.stream.stepped(joint.stamp_ns)
        self.publish(joint.stamp_ns)
        self.load.record(joint.stamp_ns, time.perf_counter() - started)

    def on_clock_jump(self, delta_s: float) -> None:
        """Sim time jumped (backwards, or forwards past the bridged window): restart the
        filter from the next measurement rather than predict across the jump."""
        dropped = self.join.drop_far_from(self.get_clock().now().nanoseconds, self.stream.window_ns)
        self.load.forget()
        if self.stream.clock_jumped(had_pending=dropped > 0):
            self.publish_diagnostics(
                convert.WARN, f"{describe_jump(delta_s, clock_publishers(self))}: filter reset"
            )

    def restart(self, joint: convert.JointSample) -> None:
        self.filter.reset_to_joints(joint.position, joint.velocity)
        self._counts["resets"] += 1

    def publish(self, stamp: int) -> None:
        idx = self.model.index
        x = self.filter.x
        out: list[tuple[Any, Any]] = []
        # only to subscribers: the covariance alone is 4N² doubles per step
        if self.wanted(self.cov_pub):
            out.append((self.cov_pub, self.encode_covariance(self.filter.P)))
        if self.wanted(self.modes_pub):
            out.append((self.modes_pub, self.encode_modes(stamp, x[idx.v], x[idx.v_dot])))
        out.append((self.estimate_pub, self.encode_estimate(stamp, x[idx.q], x[idx.qd])))
        for pub, msg in out:
            self.emit(pub, msg)
        if self.lockstep:
            self.last_output = out
        self._counts["estimates"] += 1

    def wanted(self, pub: Any) -> bool:
        """Someone takes what ``pub`` publishes: a DDS subscriber, or a node of the same host."""
        hosted = self.hosting is not None and self.hosting.subscribed(pub.topic_name)
        return hosted or pub.get_subscription_count() > 0

    # -- status -----------------------------------------------------------------------
    @property
    def counters(self) -> dict[str, int]:
        """Every counter by name (those of ``/diagnostics``)."""
        stream = self.stream
        more = {"time_jumps": stream.time_jumps, "duplicates": stream.duplicates}
        return {**self._counts, **more, "unpaired_dropped": self.join.dropped}

    def status_values(self) -> dict[str, object]:
        values: dict[str, object] = {
            **self.counters,
            **self.pinned.status(),
            "nis": f"{self.filter.nis:.4g}",
            "covariance_trace": f"{self.filter.covariance_trace:.4g}",
        }
        if self.filter.n_dist:
            values["disturbance_Nm"] = np.round(self.filter.disturbance, 4).tolist()
        return values

    def publish_diagnostics(self, level: bytes, message: str) -> None:
        status = convert.diagnostic_status(
            self.get_fully_qualified_name(), level, message, self.status_values()
        )
        self.emit(self.diag_pub, convert.diagnostic_array(self.get_clock().now().nanoseconds, [status]))

    def on_status_timer(self) -> None:
        text = "running" if self._counts["estimates"] else "waiting for measurements"
        warn, started = False, False
        if not self.lockstep:  # real time: WARN while a step takes longer than the period
            warn, text, started = self.load.status(time.monotonic(), text)
        if started:
            self.get_logger().warning(text)
        self.publish_diagnostics(convert.WARN if warn else convert.OK, text)

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.params.locked:
            response.success, response.message = False, f"reset refused: {LOCKED_REASON}"
            self.publish_diagnostics(convert.WARN, response.message)
            return response
        self.stream.reset()
        response.success = True
        response.message = "the filter restarts from the next measurement"
        return response


#: how far beyond the divergence bound's strain a measurement may go (its noise) [-]
STRAIN_MARGIN = 2.0


def _publish(pub: Any, msg: Any) -> None:
    pub.publish(msg)


def _hosted(handler: Callable[[bytes], None]) -> Callable[[bytes, str], None]:
    def on_hosted(data: bytes, _sender: str) -> None:
        handler(data)

    return on_hosted


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, "estimator", args=args, table=spec.PARAMETERS)


if __name__ == "__main__":
    raise SystemExit(main())
