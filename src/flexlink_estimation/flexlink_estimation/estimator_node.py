"""Kalman estimator node: the vibration modes that no sensor measures.

Subscribes ``joint_states`` (θ, θ̇ and, as effort, the torque the simulator or the
drives actually applied over the last period, after saturation: the filter's input)
and, with ``measurements: joints+strain``, ``strain``. Publishes, with the measurement's
stamp, ``state_estimate`` (all coordinates), ``vibration_modes`` and ``state_covariance``,
and reports NIS, covariance trace, rejected measurements and time jumps on
``/diagnostics``. One estimate per measurement step in both timing modes; with strain,
the joint and strain messages of one stamp are paired before the step.

A measurement that is not finite, mis-sized or misnamed is rejected and counted; a
repeated stamp is ignored; a stamp going backwards resets the filter (so does
``~/reset``); a stamp gap of up to 100 periods is bridged by as many predictions, a
longer one resets. On sim time, a jump of ``/clock`` itself (backwards, or forwards by
more than 100 periods) resets the filter at once and drops the half-paired measurements
of the old time. A joint or strain message whose other half never comes is dropped once
100 newer ones wait (``unpaired_dropped``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from flexlink_msgs_py import convert, names, qos, topics
from flexlink_msgs_py.clock_jumps import describe_jump, watch_clock_jumps
from flexlink_msgs_py.lockstep import MatchGate
from flexlink_msgs_py.ros_parameters import (
    ParameterError,
    as_float,
    as_float_list,
    as_int,
    as_int_list,
    as_str,
    declare,
    declare_mode,
)
from flexlink_msgs_py.runner import run_node
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.node_model import declare_model
from flexlink_sim.params import PresetError

from .filter import DISCRETISATIONS, MEASUREMENT_SETS, ArmKalmanFilter, FilterConfig, FilterError

__all__ = ["EstimatorNode", "main"]

_MAX_BRIDGED_PERIODS = 100


class EstimatorNode(Node):
    def __init__(self, name: str = "estimator", **kwargs: object):
        super().__init__(name, **kwargs)  # type: ignore[arg-type]
        self.model = declare_model(self, "the model the filter believes in")
        n = self.model.n_links
        mode = declare_mode(self)
        rate = as_float(
            "rate_hz",
            declare(
                self,
                "rate_hz",
                1000.0,
                "measurement rate (the simulator's)",
                units="Hz",
                float_range=(1.0, 20000.0),
            ),
            1.0,
            20000.0,
        )
        measurements = as_str(
            "measurements",
            declare(self, "measurements", "joints", "joints (θ, θ̇) | joints+strain"),
            MEASUREMENT_SETS,
        )
        gauge_links = as_int_list(
            "gauge_links",
            declare(
                self, "gauge_links", list(range(n)), "link (0-based) of each strain gauge, as the simulator's"
            ),
            0,
            n - 1,
        )
        gauge_x = as_float_list(
            "gauge_positions",
            declare(self, "gauge_positions", [0.0] * n, "gauge abscissae along their links", units="m"),
            len(gauge_links),
            0.0,
        )

        def positive(key: str, default: float, text: str, units: str = "", zero_ok: bool = False) -> float:
            lo = 0.0 if zero_ok else 1e-300
            return as_float(key, declare(self, key, default, text, units=units), lo)

        dist = declare(self, "disturbance_states", False, "estimate a random-walk joint torque disturbance")
        if not isinstance(dist, bool):
            raise ParameterError(f"parameter 'disturbance_states' must be true or false, got {dist!r}")
        self.config = FilterConfig(
            dt=1.0 / rate,
            discretisation=as_str(
                "discretisation",
                declare(self, "discretisation", "tustin", "tustin (the seed's) | zoh"),
                DISCRETISATIONS,
            ),
            measurements=measurements,
            gauges=tuple(zip(gauge_links, gauge_x, strict=True)) if measurements == "joints+strain" else (),
            q_theta=positive("q_theta", 1e-4, "process noise density on joint accelerations", zero_ok=True),
            q_v=positive("q_v", 1e-4, "process noise density on modal accelerations", zero_ok=True),
            r_position=positive("r_position", 1e-3, "joint angle noise std", "rad"),
            r_velocity=positive("r_velocity", 1e-3, "joint rate noise std", "rad/s"),
            r_strain=positive("r_strain", 1e-3, "strain noise std", "1/m"),
            r_strain_rate=positive("r_strain_rate", 1e-2, "strain rate noise std", "1/(m s)"),
            disturbance_states=dist,
            q_disturbance=positive(
                "q_disturbance", 1.0, "random-walk density of the disturbance", "(N m)^2/s", zero_ok=True
            ),
            p0_theta=positive("p0_theta", 1e-2, "initial std of θ", "rad"),
            p0_v=positive("p0_v", 1e-2, "initial std of v", "m"),
            p0_rate=positive("p0_rate", 1e-2, "initial std of the rates"),
            p0_disturbance=positive("p0_disturbance", 1.0, "initial std of d", "N m"),
            gate=positive("gate", 0.0, "Mahalanobis gate on the NIS (0: off)", zero_ok=True),
        )
        try:
            self.filter = ArmKalmanFilter(self.model, self.config)
        except FilterError as exc:
            raise ParameterError(str(exc)) from exc
        lockstep = mode == "lockstep"
        required = (
            as_int(
                "lockstep_output_subscribers",
                declare(
                    self,
                    "lockstep_output_subscribers",
                    1,
                    "lockstep: matched subscribers state_estimate needs before the first estimate",
                    int_range=(0, 100),
                ),
                0,
                100,
            )
            if lockstep
            else 0
        )
        required_aux = (
            as_int(
                "lockstep_aux_subscribers",
                declare(
                    self,
                    "lockstep_aux_subscribers",
                    0,
                    "lockstep: matched subscribers vibration_modes and state_covariance need (a recorder)",
                    int_range=(0, 100),
                ),
                0,
                100,
            )
            if lockstep
            else 0
        )
        self.joint_names = names.joint_names(n)
        self.coordinates = names.coordinate_names(self.model.params.modes_per_link)
        self.modes = names.mode_names(self.model.params.modes_per_link)
        self.gauge_names = names.gauge_names(gauge_links)
        self.labels = (
            names.state_names(self.model.params.modes_per_link)
            + [f"{j}_disturbance" for j in self.joint_names][: self.filter.n_dist]
        )
        state = qos.state_qos(lockstep)
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states, state)
        self.use_strain = measurements == "joints+strain"
        if self.use_strain:
            self.create_subscription(JointState, topics.STRAIN, self.on_strain, state)
        self.estimate_pub = self.create_publisher(JointState, topics.STATE_ESTIMATE, state)
        self.modes_pub = self.create_publisher(JointState, topics.VIBRATION_MODES, state)
        self.cov_pub = self.create_publisher(Float64MultiArray, topics.STATE_COVARIANCE, state)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        self.create_service(Trigger, "~/reset", self.on_reset)
        self.gate = MatchGate(
            self,
            [(self.estimate_pub, required), (self.modes_pub, required_aux), (self.cov_pub, required_aux)],
        )
        self.last_stamp: int | None = None
        self.lockstep = lockstep
        self.last_output: list[tuple[Any, Any]] = []  # lockstep: the last step's messages
        self.joint_buffer: dict[int, convert.JointSample] = {}
        self.strain_buffer: dict[int, convert.JointSample] = {}
        self.counters = {
            "estimates": 0,
            "rejected_measurements": 0,
            "gated": 0,
            "time_jumps": 0,
            "resets": 0,
            "filter_failures": 0,
            "duplicates": 0,
            "unpaired_dropped": 0,
        }
        self.dt_ns = round(self.config.dt * 1e9)
        self.clock_jumps = watch_clock_jumps(self, self.on_clock_jump, _MAX_BRIDGED_PERIODS * self.config.dt)
        self.create_timer(1.0, self.on_status_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # -- inputs ---------------------------------------------------------------------
    def on_joint_states(self, msg: JointState) -> None:
        try:
            sample = convert.read_joint_state(msg, self.joint_names, require_effort=True)
        except convert.ConversionError as exc:
            self.reject(f"joint_states: {exc}")
            return
        self.buffer(self.joint_buffer, sample)

    def on_strain(self, msg: JointState) -> None:
        try:
            sample = convert.read_joint_state(msg, self.gauge_names)
        except convert.ConversionError as exc:
            self.reject(f"strain: {exc}")
            return
        self.buffer(self.strain_buffer, sample)

    def reject(self, reason: str) -> None:
        self.counters["rejected_measurements"] += 1
        self.publish_diagnostics(convert.WARN, f"rejected measurement: {reason}")

    def buffer(self, into: dict[int, convert.JointSample], sample: convert.JointSample) -> None:
        into[sample.stamp_ns] = sample
        if len(into) > _MAX_BRIDGED_PERIODS:  # the other half of the oldest never came
            del into[min(into)]
            self.counters["unpaired_dropped"] += 1
        self.try_step(sample.stamp_ns)

    def drop_buffered_far_from(self, stamp: int) -> int:
        """Forget halves more than the bridged window away from ``stamp``: after time
        jumped, they belong to the old timeline and would pair with a new half."""
        window = _MAX_BRIDGED_PERIODS * self.dt_ns
        dropped = 0
        for buffered in (self.joint_buffer, self.strain_buffer):
            for s in [s for s in buffered if abs(s - stamp) > window]:
                del buffered[s]
                dropped += 1
        self.counters["unpaired_dropped"] += dropped
        return dropped

    def try_step(self, stamp: int) -> None:
        joint = self.joint_buffer.get(stamp)
        strain = self.strain_buffer.get(stamp) if self.use_strain else None
        if joint is None or (self.use_strain and strain is None):
            return  # wait for the other half of this stamp
        self.joint_buffer = {s: v for s, v in self.joint_buffer.items() if s > stamp}
        self.strain_buffer = {s: v for s, v in self.strain_buffer.items() if s > stamp}
        self.gate.call(self.step, joint, strain)

    # -- the filter step ----------------------------------------------------------------
    def step(self, joint: convert.JointSample, strain: convert.JointSample | None) -> None:
        stamp, dt_ns = joint.stamp_ns, self.dt_ns
        if self.last_stamp is not None and stamp == self.last_stamp:
            self.counters["duplicates"] += 1
            if self.lockstep:  # the simulator re-sent a step nobody answered: so do we
                for pub, msg in self.last_output:
                    pub.publish(msg)
            return
        if self.last_stamp is not None and stamp < self.last_stamp:
            self.counters["time_jumps"] += 1
            self.drop_buffered_far_from(stamp)
            self.publish_diagnostics(convert.WARN, "time went backwards: filter reset")
            self.last_stamp = None
        periods = 0
        if self.last_stamp is None:
            self.restart(joint)
        else:
            periods = round((stamp - self.last_stamp) / dt_ns)
            if periods > _MAX_BRIDGED_PERIODS:
                self.counters["time_jumps"] += 1
                self.publish_diagnostics(convert.WARN, f"gap of {periods} periods: filter reset")
                self.last_stamp = None
                self.step(joint, strain)
                return
        try:
            if self.last_stamp is not None:
                assert joint.effort is not None
                for _ in range(max(periods, 1)):
                    self.filter.predict(joint.effort)
            z = self.filter.measurement(
                joint.position,
                joint.velocity,
                strain.position if strain else None,
                strain.velocity if strain else None,
            )
            if not self.filter.update(z):
                self.counters["gated"] += 1
        except FilterError as exc:
            # never publish a broken estimate, and still answer this stamp (lockstep waits
            # for it): restart from the measured joints, modes at zero
            self.counters["filter_failures"] += 1
            self.publish_diagnostics(convert.ERROR, f"filter restarted from the measurement: {exc}")
            self.restart(joint)
        self.last_stamp = stamp
        self.publish(stamp)

    def on_clock_jump(self, delta_s: float) -> None:
        """Sim time jumped (backwards, or forwards past the bridged window): restart the
        filter from the next measurement rather than predict across the jump."""
        dropped = self.drop_buffered_far_from(self.get_clock().now().nanoseconds)
        if self.last_stamp is None and not dropped:
            return  # nothing was built on the old time (e.g. a replay that starts late)
        self.last_stamp = None
        self.counters["time_jumps"] += 1
        self.publish_diagnostics(convert.WARN, f"{describe_jump(delta_s)}: filter reset")

    def restart(self, joint: convert.JointSample) -> None:
        x0 = np.zeros(self.filter.n_state)
        x0[: self.model.n_links] = joint.position
        x0[self.model.n_coordinates : self.model.n_coordinates + self.model.n_links] = joint.velocity
        self.filter.reset(x0)
        self.counters["resets"] += 1

    def publish(self, stamp: int) -> None:
        idx = self.model.index
        x = self.filter.x
        out: list[tuple[Any, Any]] = []
        # only to subscribers: the covariance alone is 4N² doubles per step
        if self.cov_pub.get_subscription_count():
            out.append((self.cov_pub, convert.covariance_array(self.filter.P, self.labels)))
        if self.modes_pub.get_subscription_count():
            out.append((self.modes_pub, convert.joint_state(stamp, self.modes, x[idx.v], x[idx.v_dot])))
        out.append((self.estimate_pub, convert.joint_state(stamp, self.coordinates, x[idx.q], x[idx.qd])))
        for pub, msg in out:
            pub.publish(msg)
        if self.lockstep:
            self.last_output = out
        self.counters["estimates"] += 1

    # -- status -----------------------------------------------------------------------
    def publish_diagnostics(self, level: bytes, message: str) -> None:
        values: dict[str, object] = {
            **self.counters,
            "nis": f"{self.filter.nis:.4g}",
            "covariance_trace": f"{self.filter.covariance_trace:.4g}",
        }
        if self.filter.n_dist:
            values["disturbance_Nm"] = np.round(self.filter.disturbance, 4).tolist()
        status = convert.diagnostic_status(self.get_fully_qualified_name(), level, message, values)
        self.diag_pub.publish(convert.diagnostic_array(self.get_clock().now().nanoseconds, [status]))

    def on_status_timer(self) -> None:
        self.publish_diagnostics(
            convert.OK, "running" if self.counters["estimates"] else "waiting for measurements"
        )

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.last_stamp = None
        response.success = True
        response.message = "the filter restarts from the next measurement"
        return response


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, "estimator", (ParameterError, PresetError, ModeShapeError), args=args)


if __name__ == "__main__":
    raise SystemExit(main())
