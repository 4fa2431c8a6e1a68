"""The estimator node: names, stamps, one estimate per step, bad measurements rejected."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from ros_harness import DISCOVERY_TIMEOUT, controller_node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from flexlink_estimation.node.estimator_node import EstimatorNode
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.parameters.on_node import ParameterError
from flexlink_sim.node.simulator_node import SimulatorNode

InverseDynamicsNode = controller_node("inverse_dynamics")


class Listener(Node):
    def __init__(self, lockstep: bool, **kwargs):
        super().__init__("listener", **kwargs)
        state = qos.state_qos(lockstep)
        self.got: dict[str, list] = {
            topics.STATE_ESTIMATE: [],
            topics.VIBRATION_MODES: [],
            topics.STATE_COVARIANCE: [],
            topics.JOINT_STATES: [],
        }
        for topic, kind in [
            (topics.STATE_ESTIMATE, JointState),
            (topics.VIBRATION_MODES, JointState),
            (topics.STATE_COVARIANCE, Float64MultiArray),
            (topics.JOINT_STATES, JointState),
        ]:
            self.create_subscription(kind, topic, lambda m, t=topic: self.got[t].append(m), state)
        self.measurements = self.create_publisher(JointState, topics.JOINT_STATES, state)


@pytest.mark.parametrize("measurements", ["joints", "joints+strain"])
def test_estimates_have_the_right_names_and_the_measurement_stamps(ros, measurements):
    listener = ros.add(Listener, lockstep=True)
    ros.add(
        InverseDynamicsNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "state_source": "estimate",
            "setpoint": [1.0, 1.4],
            "kp": [10.5, 15.5],
            "kd": [10.9, 15.0],
        },
    )
    est = ros.add(
        EstimatorNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "measurements": measurements,
            "disturbance_states": True,
            "lockstep_output_subscribers": 2,
        },
    )
    subs = ["joint_states=2"] + (["strain=1"] if measurements == "joints+strain" else [])
    sim = ros.add(
        SimulatorNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "duration": 0.2,
            "noise_position_std": [1e-3, 1e-3],
            "start_subscribers": subs,
        },
    )
    ros.spin_until(lambda: sim.done, 30.0, "the run")
    ros.spin_until(
        lambda: len(listener.got[topics.STATE_ESTIMATE]) == 201, DISCOVERY_TIMEOUT, "every estimate"
    )
    estimates = listener.got[topics.STATE_ESTIMATE]
    assert list(estimates[-1].name) == names.coordinate_names([2, 2])
    assert list(listener.got[topics.VIBRATION_MODES][-1].name) == names.mode_names([2, 2])
    measured = [convert.time_to_ns(m.header.stamp) for m in listener.got[topics.JOINT_STATES]]
    assert [convert.time_to_ns(m.header.stamp) for m in estimates] == measured[:201]
    P, labels = convert.read_covariance(listener.got[topics.STATE_COVARIANCE][-1])
    assert P.shape == (14, 14)  # 12 states + 2 disturbance torques
    assert labels[-1] == "joint2_disturbance"
    np.testing.assert_allclose(P, P.T)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    assert est.counters["estimates"] == 201
    for m in estimates:
        assert np.all(np.isfinite(m.position))
    # the estimate follows the truth
    np.testing.assert_allclose(est.filter.x[:2], sim.sim.x[:2], atol=5e-3)


def joint_state(stamp_ns, position, velocity=(0.0, 0.0), effort=(0.0, 0.0), names_=("joint1", "joint2")):
    return convert.joint_state(
        stamp_ns, list(names_), np.array(position), np.array(velocity), np.array(effort)
    )


def test_bad_measurements_are_rejected_and_time_jumps_reset(ros):
    listener = ros.add(Listener, lockstep=False)
    est = ros.add(EstimatorNode, {"preset": "book", "mode": "realtime"})
    ros.spin_until(lambda: listener.measurements.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: est.estimate_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    pub = listener.measurements
    good = [joint_state(k * 1_000_000, [0.01 * k, 0.0]) for k in range(3)]
    bad = [
        joint_state(3_000_000, [np.nan, 0.0]),
        joint_state(3_000_000, [0.0, 0.0], names_=("joint1", "jointX")),
        convert.joint_state(3_000_000, ["joint1", "joint2"], np.zeros(2), np.zeros(2)),
    ]  # no effort
    for k, msg in enumerate(good):
        pub.publish(msg)
        ros.spin_until(lambda k=k: est.stream.last_stamp == k * 1_000_000, DISCOVERY_TIMEOUT, "a step")
    for msg in bad:
        pub.publish(msg)
    ros.spin_until(lambda: est.counters["rejected_measurements"] == 3, DISCOVERY_TIMEOUT, "three rejections")
    assert est.counters["estimates"] == 3
    pub.publish(good[-1])  # the same stamp again
    ros.spin_until(lambda: est.counters["duplicates"] == 1, DISCOVERY_TIMEOUT, "the duplicate")
    pub.publish(joint_state(1_000_000, [0.0, 0.0]))  # backwards
    ros.spin_until(lambda: est.counters["time_jumps"] == 1, DISCOVERY_TIMEOUT, "the time jump")
    assert est.counters["resets"] == 2
    ros.spin_until(lambda: len(listener.got[topics.STATE_ESTIMATE]) == 4, DISCOVERY_TIMEOUT, "the estimates")
    for m in listener.got[topics.STATE_ESTIMATE]:
        assert np.all(np.isfinite(m.position))


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"discretisation": "euler"}, "tustin, zoh"),
        ({"r_position": 0.0}, "r_position"),
        ({"measurements": "joints+strain", "gauge_positions": [0.0]}, "gauge_positions"),
    ],
)
def test_bad_estimator_parameters_are_clear_errors(ros, params, message):
    with pytest.raises(ParameterError, match=message):
        ros.add(EstimatorNode, {"preset": "book", **params})


def test_reset_service_restarts_the_filter_from_the_next_measurement(ros):
    from std_srvs.srv import Trigger

    listener = ros.add(Listener, lockstep=False)
    est = ros.add(EstimatorNode, {"preset": "book", "mode": "realtime"})
    ros.spin_until(lambda: listener.measurements.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    listener.measurements.publish(joint_state(0, [0.1, 0.2]))
    ros.spin_until(lambda: est.counters["estimates"] == 1, DISCOVERY_TIMEOUT, "the first estimate")
    client = listener.create_client(Trigger, "/estimator/reset")
    assert client.wait_for_service(timeout_sec=DISCOVERY_TIMEOUT)
    future = client.call_async(Trigger.Request())
    ros.spin_until(future.done, DISCOVERY_TIMEOUT, "the reset")
    assert future.result().success
    listener.measurements.publish(joint_state(1_000_000, [0.5, 0.6]))
    ros.spin_until(lambda: est.counters["estimates"] == 2, DISCOVERY_TIMEOUT, "the next estimate")
    assert est.counters["resets"] == 2
    np.testing.assert_allclose(est.filter.x[:2], [0.5, 0.6], atol=1e-6)  # restarted from the measurement


class ClockSource(Node):
    """Plays the part of whatever publishes /clock (a simulator being reset, a bag
    replayed in a loop), with the measurements stamped on its time."""

    def __init__(self, **kwargs):
        super().__init__("clock_source", **kwargs)
        state = qos.state_qos(False)
        self.clock = self.create_publisher(Clock, topics.CLOCK, qos.LOCKSTEP_QOS)
        self.joints = self.create_publisher(JointState, topics.JOINT_STATES, state)
        self.strain = self.create_publisher(JointState, topics.STRAIN, state)
        self.warnings: list[str] = []
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics, qos.STATUS_QOS)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.warnings += [s.message for s in msg.status if s.level == convert.WARN]


def test_a_jump_of_clock_itself_resets_the_filter_and_drops_the_old_halves(ros):
    """On sim time: /clock going back 4 s, or forward 995 s, resets the filter at the jump,
    before any measurement of the new time, and forgets a strain half of the old time
    (it would pair with the new joint message of that stamp); the estimates of the new
    time are finite. A step of 50 ms (under the 100-period window) is no jump."""
    src = ros.add(ClockSource)
    est = ros.add(
        EstimatorNode,
        {"preset": "book", "mode": "realtime", "measurements": "joints+strain", "use_sim_time": True},
    )
    for pub in (src.clock, src.joints, src.strain):
        ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: est.diag_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")

    def now(t_ns: int) -> None:
        src.clock.publish(convert.clock(t_ns))
        ros.spin_until(lambda: est.get_clock().now().nanoseconds == t_ns, DISCOVERY_TIMEOUT, "the clock")

    def measure(t_ns: int, strain: bool = True) -> None:
        src.joints.publish(joint_state(t_ns, [0.1, 0.2]))
        if strain:
            n = len(est.gauge_names)
            src.strain.publish(convert.joint_state(t_ns, est.gauge_names, np.zeros(n), np.zeros(n)))

    ms, s = 1_000_000, 1_000_000_000
    for k in range(5):
        now(5 * s + k * ms)
        measure(5 * s + k * ms)
        ros.spin_until(lambda k=k: est.stream.last_stamp == 5 * s + k * ms, DISCOVERY_TIMEOUT, "a step")
    stale = 5 * s + 5 * ms
    src.strain.publish(convert.joint_state(stale, est.gauge_names, np.ones(2), np.ones(2)))
    ros.spin_until(lambda: est.join.pending("strain", stale), DISCOVERY_TIMEOUT, "the lone strain half")
    assert est.counters["time_jumps"] == 0

    now(1 * s)  # back by 4.004 s
    assert est.counters["time_jumps"] == 1
    assert est.stream.last_stamp is None
    assert not est.join.pending("strain", stale)
    for k in range(3):
        measure(1 * s + k * ms)
        ros.spin_until(lambda k=k: est.stream.last_stamp == 1 * s + k * ms, DISCOVERY_TIMEOUT, "a step")
    now(1 * s + 50 * ms)  # within the window: bridged, no jump
    assert est.counters["time_jumps"] == 1
    now(1000 * s)  # forward by 999 s
    assert est.counters["time_jumps"] == 2
    assert est.stream.last_stamp is None
    measure(1000 * s)
    ros.spin_until(lambda: est.stream.last_stamp == 1000 * s, DISCOVERY_TIMEOUT, "a step")
    assert est.counters["time_jumps"] == 2  # the gap in stamps is not counted twice
    assert est.counters["estimates"] == 9
    assert est.counters["resets"] == 3
    assert np.all(np.isfinite(est.filter.x))
    ros.spin_until(lambda: len(src.warnings) >= 2, DISCOVERY_TIMEOUT, "the warnings")
    assert src.warnings[:2] == [
        "/clock jumped back by 4.004 s (/clock from /clock_source): filter reset",
        "/clock jumped forward by 998.95 s (/clock from /clock_source): filter reset",
    ]


def test_joint_messages_whose_strain_never_comes_are_dropped_not_hoarded(ros):
    src = ros.add(ClockSource)
    est = ros.add(EstimatorNode, {"preset": "book", "mode": "realtime", "measurements": "joints+strain"})
    ros.spin_until(lambda: src.joints.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    for k in range(130):  # one at a time: the real-time QoS keeps only the newest samples
        src.joints.publish(joint_state(k * 1_000_000, [0.1, 0.2]))
        ros.spin_until(
            lambda k=k: est.join.pending("joints", k * 1_000_000), DISCOVERY_TIMEOUT, "the message"
        )
    assert est.counters["unpaired_dropped"] == 30
    assert est.join.pending_stamps("joints") == [k * 1_000_000 for k in range(30, 130)]
    assert est.counters["estimates"] == 0


def _fed_estimator(ros, mode: str):
    """An estimator in ``mode`` and ``send(k)``: step k's measurement (θ = (0.01 k, 0)) on
    the estimator's own clock (a /clock first in lockstep), once it has been filtered."""
    lockstep = mode == "lockstep"
    listener = ros.add(Listener, lockstep=lockstep)
    params = {"preset": "book", "mode": mode, "use_sim_time": lockstep}
    if lockstep:
        params["lockstep_output_subscribers"] = 1
    est = ros.add(EstimatorNode, params)
    clock = listener.create_publisher(Clock, topics.CLOCK, qos.LOCKSTEP_QOS)
    for pub in [listener.measurements, *([clock] if lockstep else [])]:
        ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: est.estimate_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    dt = round(est.config.dt * 1e9)
    base = 0 if lockstep else est.get_clock().now().nanoseconds

    def stamp(k: int) -> int:
        return base + k * dt

    def send(k: int) -> None:
        if lockstep:
            clock.publish(convert.clock(stamp(k)))
            now = est.get_clock().now
            ros.spin_until(lambda: now().nanoseconds == stamp(k), DISCOVERY_TIMEOUT, "the clock")
        listener.measurements.publish(joint_state(stamp(k), [0.01 * k, 0.0]))
        ros.spin_until(lambda: est.stream.last_stamp == stamp(k), DISCOVERY_TIMEOUT, "a step")

    return listener, est, send, stamp


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_far_future_measurement_is_refused_not_filtered(ros, mode):
    """One joint_states stamped 2147483000 s: before, the estimator restarted on it and
    published an estimate stamped there, which silenced every controller. Now it is
    refused on the node's own clock (sim time in lockstep, the wall clock in real time),
    counted and said; the real measurements before and after are filtered as one stream."""
    listener, est, send, stamp = _fed_estimator(ros, mode)
    for k in range(3):
        send(k)
    far = 2_147_483_000 * 1_000_000_000
    listener.measurements.publish(joint_state(far, [1e3, 1e3]))
    ros.spin_until(lambda: est.counters["future_measurements"] == 1, DISCOVERY_TIMEOUT, "the refusal")
    for k in range(3, 6):
        send(k)
    assert est.counters["estimates"] == 6
    assert est.counters["resets"] == 1  # the first measurement only: no restart on the far one
    assert est.counters["time_jumps"] == 0
    ros.spin_until(lambda: len(listener.got[topics.STATE_ESTIMATE]) == 6, DISCOVERY_TIMEOUT, "the estimates")
    stamps = [convert.time_to_ns(m.header.stamp) for m in listener.got[topics.STATE_ESTIMATE]]
    assert stamps == [stamp(k) for k in range(6)]


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_measurement_the_arm_cannot_give_is_refused_not_used_to_restart(ros, mode):
    """A joint angle of 1e308 rad: before, it was taken, the filter restarted "from the
    measurement" and the estimate was 1e308. Now an angle beyond max_abs_joint_angle, a
    rate beyond max_abs_joint_rate and a torque beyond the robot's actuator_limit are each
    refused with the reason; the stream goes on from the real measurements."""
    listener, est, send, stamp = _fed_estimator(ros, mode)
    said: list[str] = []
    me = est.get_fully_qualified_name()
    listener.create_subscription(
        DiagnosticArray,
        topics.DIAGNOSTICS,
        lambda arr: said.extend(s.message for s in arr.status if s.name == me and s.level == convert.WARN),
        qos.STATUS_QOS,
    )
    for k in range(3):
        send(k)
    bad = [
        joint_state(stamp(3), [1e308, 0.0]),
        joint_state(stamp(3), [0.0, 0.0], velocity=(0.0, -2e4)),
        joint_state(stamp(3), [0.0, 0.0], effort=(0.0, 101.0)),  # the book preset: 100 N m a joint
    ]
    for msg in bad:
        listener.measurements.publish(msg)
    ros.spin_until(lambda: est.counters["rejected_measurements"] == 3, DISCOVERY_TIMEOUT, "the refusals")
    for k in range(3, 5):
        send(k)
    assert est.counters["estimates"] == 5
    assert est.counters["resets"] == 1
    ros.spin_until(lambda: len(listener.got[topics.STATE_ESTIMATE]) == 5, DISCOVERY_TIMEOUT, "the estimates")
    for m in listener.got[topics.STATE_ESTIMATE]:
        assert np.all(np.abs(m.position) < 1.0)
    ros.spin_until(lambda: len(said) >= 3, DISCOVERY_TIMEOUT, "the reasons")
    why = "rejected measurement: joint_states: "
    assert said[:3] == [
        f"{why}joint1 angle 1e+308 rad beyond max_abs_joint_angle 1000 rad: not what the arm can give",
        f"{why}joint2 rate -20000 rad/s beyond max_abs_joint_rate 10000 rad/s: not what the arm can give",
        f"{why}joint2 torque 101 N m beyond the robot's actuator_limit 100 N m: not what the arm can give",
    ]


def test_a_strain_the_arm_cannot_give_is_refused_with_the_gauge(ros):
    """A curvature of 1e308 1/m, or a rate of it beyond what the simulator's divergence
    bounds allow, is refused before it is joined to its joint half: the filter never sees
    it, and the next real pair is estimated."""
    src = ros.add(ClockSource)
    est = ros.add(EstimatorNode, {"preset": "book", "mode": "realtime", "measurements": "joints+strain"})
    for pub in (src.joints, src.strain):
        ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    n = len(est.gauge_names)
    bound, rate_bound = est.strain_bounds
    assert np.all(bound > 0)
    assert np.all(rate_bound > bound)  # 10^4 rad/s against 10^3
    for k, (strain, rate) in enumerate([(1e308, 0.0), (0.0, 2 * float(rate_bound[0]))]):
        src.strain.publish(
            convert.joint_state(k * 1_000_000, est.gauge_names, np.full(n, strain), np.full(n, rate))
        )
        ros.spin_until(
            lambda k=k: est.counters["rejected_measurements"] == k + 1, DISCOVERY_TIMEOUT, "a refusal"
        )
    assert not est.join.pending("strain", 0)
    ros.spin_until(lambda: len(src.warnings) >= 2, DISCOVERY_TIMEOUT, "the reasons")
    gauge = est.gauge_names[0]
    assert src.warnings[0].startswith(f"rejected measurement: strain: {gauge} curvature 1e+308 1/m beyond")
    assert src.warnings[1].startswith(f"rejected measurement: strain: {gauge} curvature rate ")
    src.joints.publish(joint_state(5_000_000, [0.1, 0.2]))
    src.strain.publish(convert.joint_state(5_000_000, est.gauge_names, np.zeros(n), np.zeros(n)))
    ros.spin_until(lambda: est.counters["estimates"] == 1, DISCOVERY_TIMEOUT, "the estimate")
