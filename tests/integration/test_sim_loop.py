"""The simulator and inverse-dynamics nodes, spun in-process over real DDS."""

from __future__ import annotations

import re

import numpy as np
import pytest
from probe import Probe, all_sim_topics
from rclpy.parameter import Parameter
from ros_harness import DISCOVERY_TIMEOUT, RosHarness, controller_node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.parameters.on_node import ParameterError
from flexlink_sim.model.dynamics import build_model, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import PresetError, load_preset
from flexlink_sim.node.simulator_node import SimulatorNode

InverseDynamicsNode = controller_node("inverse_dynamics")

# the probe records commands too, so the controller waits for both subscribers
BOOK_ID = {
    "preset": "book",
    "mode": "lockstep",
    "state_source": "truth",
    "setpoint": [1.0, 1.4],
    "kp": [0.2, 0.2],
    "kd": [0.1, 0.1],
    "lockstep_command_subscribers": 2,  # the simulator and the probe,
}


def run_lockstep(
    ros, duration: float, sim_params: dict, ctrl_params: dict | None
) -> tuple[Probe, SimulatorNode]:
    probe = ros.add(Probe, lockstep=True)
    if ctrl_params is not None:
        ros.add(InverseDynamicsNode, ctrl_params)
    sim = ros.add(
        SimulatorNode,
        {"mode": "lockstep", "duration": duration, "start_subscribers": all_sim_topics(), **sim_params},
    )
    ros.spin_until(lambda: sim.done, 60.0, "the simulator to finish")
    steps = round(duration * 1000)
    ros.spin_until(lambda: len(probe.got[topics.JOINT_STATES]) > steps, DISCOVERY_TIMEOUT, "the last step")
    return probe, sim


def realtime(ros, **params) -> tuple[Probe, SimulatorNode]:
    """A real-time simulator at 200 Hz with a probe whose command publisher is matched."""
    probe = ros.add(Probe, lockstep=False)
    sim = ros.add(SimulatorNode, {"preset": "book", "mode": "realtime", "rate_hz": 200.0, **params})
    ros.spin_until(lambda: probe.commands.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    return probe, sim


def test_topics_types_and_names_follow_the_design(ros):
    probe, _ = run_lockstep(ros, 0.05, {"preset": "book"}, BOOK_ID)
    graph = dict(probe.get_topic_names_and_types())
    for topic in (
        topics.JOINT_STATES,
        topics.STRAIN,
        topics.TRUE_STATE,
        topics.END_EFFECTOR,
        topics.CONTACT_WRENCH,
        topics.ARM_MARKER,
        topics.CLOCK,
        topics.DIAGNOSTICS,
        topics.EFFORT_COMMANDS,
        topics.JOINT_COMMAND,
    ):
        assert graph[probe.resolve_topic_name(topic)] == [topics.TOPIC_TYPES[topic]]
    js = probe.got[topics.JOINT_STATES][-1]
    assert list(js.name) == ["joint1", "joint2"]
    assert len(js.effort) == 2
    assert list(probe.got[topics.STRAIN][-1].name) == ["link1_gauge1", "link2_gauge1"]
    assert list(probe.got[topics.TRUE_STATE][-1].name) == names.coordinate_names([2, 2])
    assert probe.got[topics.END_EFFECTOR][-1].header.frame_id == "base_link"
    assert probe.got[topics.ARM_MARKER][-1].type == Marker.LINE_STRIP
    clocks = [convert.time_to_ns(c.clock) for c in probe.got[topics.CLOCK]]
    assert clocks == [k * 1_000_000 for k in range(51)]
    stamps = [convert.time_to_ns(m.header.stamp) for m in probe.got[topics.JOINT_STATES]]
    assert stamps == clocks  # lockstep: stamp = /clock = k·dt
    assert len(probe.got[topics.JOINT_COMMAND]) >= 50  # one per step
    answered = [convert.time_to_ns(m.header.stamp) for m in probe.got[topics.JOINT_COMMAND]]
    assert answered == stamps[: len(answered)]  # each command carries the stamp it answers


def test_lockstep_runs_give_identical_data(ros):
    def one_run():
        harness = RosHarness()
        try:
            probe, _ = run_lockstep(
                harness,
                0.3,
                {
                    "preset": "deluca",
                    "noise_position_std": [1e-3, 1e-3],
                    "disturbance_noise_std": [0.01, 0.01],
                    "seed": 7,
                },
                {
                    **BOOK_ID,
                    "preset": "deluca",
                    "setpoint": [0.2, 0.3],
                    "kp": [10.5, 15.5],
                    "kd": [10.9, 15.0],
                },
            )
            return (
                [
                    list(m.position) + list(m.velocity) + list(m.effort)
                    for m in probe.got[topics.JOINT_STATES]
                ],
                [list(m.position) for m in probe.got[topics.TRUE_STATE]],
                [list(m.effort) for m in probe.got[topics.JOINT_COMMAND]][:300],
            )
        finally:
            harness.close()

    first, second = one_run(), one_run()
    assert len(first[0]) == 301
    assert first == second


def test_5_2_5_1_through_ros_equals_the_pure_loop_and_the_closed_form(ros):
    """The §5.2.5.1 run over DDS equals the pure-core loop with the same 1 kHz hold to
    rounding (the transport adds nothing), and both follow ë + K_d ė + K_p e = 0."""
    probe, _ = run_lockstep(ros, 3.0, {"preset": "book"}, BOOK_ID)
    theta_ros = np.array([m.position[:2] for m in probe.got[topics.TRUE_STATE]])
    model = build_model(load_preset("book"))
    gains = InverseDynamicsGains(np.array([0.2, 0.2]), np.array([0.1, 0.1]))
    theta_d, z = np.array([1.0, 1.4]), np.zeros(2)
    x = np.zeros(12)
    pure = [x[:2].copy()]
    for k in range(3000):
        tau = inverse_dynamics_torque(model, x[:6], x[6:], theta_d, z, z, gains)
        x = rk4_step(dynamics, k * 1e-3, x, 1e-3, tau, model)
        pure.append(x[:2].copy())
    np.testing.assert_allclose(theta_ros, np.array(pure), rtol=0, atol=1e-12)
    t = 1e-3 * np.arange(3001)
    disc = np.emath.sqrt(0.1**2 - 4 * 0.2)
    r1, r2 = (-0.1 + disc) / 2, (-0.1 - disc) / 2
    for j in range(2):
        e0 = -theta_d[j]
        c1 = (0.0 - r2 * e0) / (r1 - r2)
        e = np.real(c1 * np.exp(r1 * t) + (e0 - c1) * np.exp(r2 * t))
        np.testing.assert_allclose(theta_ros[:, j] - theta_d[j], e, atol=1e-3)


def test_a_real_time_run_starts_when_its_subscribers_are_matched_so_a_recorder_gets_step_0(ros):
    sim = ros.add(
        SimulatorNode,
        {"preset": "book", "mode": "realtime", "rate_hz": 200.0, "start_subscribers": all_sim_topics()},
    )
    ros.spin_for(0.3)  # 60 periods: a simulator that did not wait would have stepped
    assert sim.counts["steps"] == 0
    assert not sim.started
    probe = ros.add(Probe, lockstep=False)
    ros.spin_until(lambda: len(probe.got[topics.CLOCK]) >= 10, DISCOVERY_TIMEOUT, "ten steps")
    first = probe.got[topics.CLOCK][0].clock
    assert (first.sec, first.nanosec) == (0, 0)  # step 0's /clock: the probe missed nothing


@pytest.mark.realtime
def test_watchdog_trips_without_commands_and_recovers(ros):
    probe, sim = realtime(ros, command_timeout=1.0)
    good = convert.effort_command(np.array([0.1, 0.2]))  # every 20 ms, as a controller sends
    probe.create_timer(0.02, lambda: probe.commands.publish(good))
    ros.spin_until(lambda: list(sim.realtime.command) == [0.1, 0.2], DISCOVERY_TIMEOUT, "the good command")
    for data in ([np.nan, 0.0], [1.0], [], [0.0, np.inf], [1.0, 2.0, 3.0]):
        probe.commands.publish(Float64MultiArray(data=data))
    ros.spin_until(lambda: sim.counters["rejected_commands"] == 5, DISCOVERY_TIMEOUT, "five rejections")
    assert sim.status_values()["dropped_by_node"] == "/probe rejected 5"
    ros.spin_for(0.1)
    assert list(sim.realtime.command) == [0.1, 0.2]
    assert probe.last_effort() == [0.1, 0.2]
    ros.spin_until(
        lambda: any(s.message.startswith("rejected command") for s in probe.statuses()), 2.0, "a WARN"
    )


@pytest.mark.realtime
def test_real_time_counts_late_commands_and_times_the_answers(ros):
    """A probe answers every joint_states: each answer is timed against the publication;
    once it stops answering, every step is late (the issue's "missed period")."""
    probe, sim = realtime(ros, command_timeout=1.0)
    answering = {"on": True}

    def answer(_msg: JointState) -> None:
        if answering["on"]:
            probe.commands.publish(convert.effort_command(np.zeros(2)))

    probe.create_subscription(JointState, topics.JOINT_STATES, answer, qos.state_qos(False))
    ros.spin_until(lambda: sim.realtime.latency.count >= 100, 10.0, "100 timed answers")
    lat = sim.realtime.latency.summary_us()
    # how fast the answers come is this machine's (bench.py reports it); what is tested is
    # that each is timed and counted
    assert 0.0 < lat["p50_us"] <= lat["p99_us"] <= lat["max_us"]
    assert 0 <= sim.counters["late_commands"] <= sim.counters["commanded_steps"]
    assert sim.status_values()["command_latency_p99_us"] == lat["p99_us"]
    answering["on"] = False
    ros.spin_for(0.05)  # what is in flight
    late, steps = sim.counters["late_commands"], sim.counters["steps"]
    ros.spin_until(lambda: sim.counters["steps"] >= steps + 40, 5.0, "40 more steps")
    assert sim.counters["late_commands"] - late == sim.counters["steps"] - steps
    assert 0 < sim.counters["commanded_steps"] <= sim.counters["steps"]


def test_saturation_limits_the_applied_torque_counts_it_and_says_so(ros):
    """Before, a command beyond max_effort (1e308 N m) was clipped without a word."""
    probe, sim = realtime(ros, command_timeout=1.0, max_effort=[0.5, 0.5])
    strong = convert.effort_command(np.array([3.0, -0.2]))
    probe.create_timer(0.02, lambda: probe.commands.publish(strong))
    ros.spin_until(lambda: probe.last_effort() == [0.5, -0.2], DISCOVERY_TIMEOUT, "the saturated command")
    ros.spin_until(lambda: sim.counters["saturated_steps"] >= 10, DISCOVERY_TIMEOUT, "counted steps")
    assert sim.counters["saturated_steps"] <= sim.counters["steps"]
    said = "saturated: joint1 commanded 3 N m, applied 0.5 N m (max_effort; "
    ros.spin_until(
        lambda: any(s.message.startswith(said) for s in probe.statuses()), DISCOVERY_TIMEOUT, "the WARN"
    )


def test_divergence_stops_integration_and_reset_restores_x0(ros):
    probe, sim = realtime(ros, preset="deluca", command_timeout=1.0, max_abs_rate=2.0)
    probe.commands.publish(convert.effort_command(np.array([50.0, 50.0])))
    ros.spin_until(lambda: sim.sim.diverged is not None, DISCOVERY_TIMEOUT, "divergence")
    ros.spin_until(
        lambda: any(s.level == convert.ERROR for s in probe.statuses()), DISCOVERY_TIMEOUT, "an ERROR"
    )
    frozen = sim.sim.x.copy()
    ros.spin_for(0.05)
    np.testing.assert_array_equal(sim.sim.x, frozen)
    assert np.all(np.isfinite(frozen))
    client = probe.create_client(Trigger, "/simulator/reset")
    assert client.wait_for_service(timeout_sec=DISCOVERY_TIMEOUT)
    probe.commands.publish(convert.effort_command(np.zeros(2)))
    future = client.call_async(Trigger.Request())
    ros.spin_until(future.done, DISCOVERY_TIMEOUT, "the reset")
    assert future.result().success
    assert sim.sim.diverged is None
    assert sim.sim.diverged_at is None
    np.testing.assert_array_equal(sim.sim.x[:6], np.zeros(6))


def test_a_run_that_leaves_the_small_deflection_model_says_so_with_the_step_and_the_figures(ros):
    """deluca starting with v₁₁ = 0.3 (link 1 tip slope 0.197 rad, w/L 0.112): outside the
    default bound from the initial state, a WARN on /diagnostics that names the step, the
    link and the figures, and the counts in the status values; a bound that holds the
    deflection counts nothing."""
    probe, sim = realtime(ros, preset="deluca", initial_modes=[0.3, 0.0, 0.0, 0.0], command_timeout=1.0)

    def left() -> list:
        return [s for s in probe.statuses() if "left the small-deflection model" in s.message]

    ros.spin_until(lambda: bool(left()), DISCOVERY_TIMEOUT, "the WARN")
    status = left()[0]
    assert status.level == convert.WARN
    assert re.search(r"at step 0 \(t = 0\.000 s\): link 1 tip slope 0\.197 rad, w/L 0\.112", status.message)
    values = {kv.key: kv.value for kv in status.values}
    assert int(values["validity_steps_outside"]) >= 1
    assert int(values["validity_excursions"]) == 1
    assert float(values["validity_bound_tip_slope_rad"]) == 0.15
    assert float(values["validity_max_tip_slope_rad"]) > 0.15
    assert sim.counters["validity_steps_outside"] >= 1


def test_a_looser_validity_bound_counts_nothing(ros):
    _probe, sim = realtime(
        ros,
        preset="deluca",
        initial_modes=[0.3, 0.0, 0.0, 0.0],
        command_timeout=1.0,
        validity_max_tip_slope=0.5,
        validity_max_deflection_ratio=0.5,
    )
    ros.spin_until(lambda: sim.counters["steps"] >= 200, DISCOVERY_TIMEOUT, "200 steps")
    assert sim.sim.validity is not None
    assert sim.sim.validity.steps_outside == 0
    assert sim.sim.validity.max_tip_slope == pytest.approx(0.197, abs=0.01)


def test_controller_refuses_invalid_gains_and_keeps_the_old_ones(ros):
    ctrl = ros.add(InverseDynamicsNode, {"preset": "book", "kp": [1.0, 2.0], "kd": [1.0, 1.0]})
    for bad in ([-1.0, 2.0], [1.0], [float("nan"), 1.0], [0.0, 1.0]):
        result = ctrl.set_parameters([Parameter("kp", value=bad)])[0]
        assert not result.successful
        assert result.reason
    np.testing.assert_array_equal(ctrl.law.gains.kp, [1.0, 2.0])
    assert ctrl.set_parameters([Parameter("kp", value=[3.0, 4.0])])[0].successful
    np.testing.assert_array_equal(ctrl.law.gains.kp, [3.0, 4.0])


@pytest.mark.parametrize(
    ("params", "error", "message"),
    [
        ({"preset": "nope"}, PresetError, "book, deluca, single"),
        ({"preset": "book", "initial_positions": [0.0]}, ParameterError, "initial_positions"),
        ({"preset": "book", "mode": "fast"}, ParameterError, "realtime, lockstep"),
        ({"preset": "book", "max_effort": [1.0, -1.0]}, ParameterError, "max_effort"),
        ({"preset": "book", "start_subscribers": ["nowhere=1"]}, ParameterError, "start_subscribers"),
        ({"preset": "book", "gauge_links": [5]}, ParameterError, "gauge_links"),
        ({"preset": "deluca", "validity_max_tip_slope": 0.0}, ParameterError, "validity_max_tip_slope"),
        (
            {"preset": "deluca", "validity_max_deflection_ratio": 1.5},
            ParameterError,
            "validity_max_deflection",
        ),
    ],
)
def test_bad_simulator_parameters_are_clear_errors(ros, params, error, message):
    with pytest.raises(error, match=message):
        ros.add(SimulatorNode, params)


def trajectory_msg(names, stamp_s, points):
    """A JointTrajectory: ``points`` of (time_from_start [s], positions, velocities)."""
    from builtin_interfaces.msg import Duration as DurationMsg
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), round((stamp_s % 1) * 1e9)
    for t, p, v in points:
        when = DurationMsg(sec=int(t), nanosec=round((t % 1) * 1e9))
        msg.points.append(JointTrajectoryPoint(positions=p, velocities=v, time_from_start=when))
    return msg


def test_joint_reference_trajectories_replace_the_setpoint_and_bad_ones_are_refused(ros):
    """Names in any order; a trajectory stamped 5 s starts then (the set-point before), is
    cubic with velocities; a bad one is refused whole with its reason, the good one kept."""
    from trajectory_msgs.msg import JointTrajectory

    from flexlink_control.reference.trajectory import Trajectory

    ctrl = ros.add(InverseDynamicsNode, {"preset": "book", "setpoint": [1.0, 1.4]})
    pub = ctrl.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    pub.publish(
        trajectory_msg(
            ["joint2", "joint1"], 5.0, [(1.0, [0.3, 0.2], [0.02, 0.01]), (2.0, [0.5, 0.4], [0.0, 0.0])]
        )
    )
    ros.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), DISCOVERY_TIMEOUT, "the trajectory")
    np.testing.assert_array_equal(ctrl.schedule.sample(4.0).theta, [1.0, 1.4])
    at = ctrl.schedule.sample(6.0)
    np.testing.assert_allclose(at.theta, [0.2, 0.3])
    np.testing.assert_allclose(at.theta_dot, [0.01, 0.02])
    np.testing.assert_allclose(ctrl.schedule.sample(9.0).theta, [0.4, 0.5])
    kept = ctrl.schedule.latest
    probe = ros.add(Probe, lockstep=False)  # hears the controller's reasons on /diagnostics
    ros.spin_until(lambda: ctrl.io.diag_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "the probe")
    bad = [
        (["joint1", "joint2"], [(1.0, [float("nan"), 0.0], [])], "positions must be finite"),
        (["joint1", "joint2"], [(2.0, [0.0, 0.0], []), (1.0, [0.0, 0.0], [])], "increase strictly"),
        (["joint1", "joint9"], [(1.0, [0.0, 0.0], [])], "missing names"),
        (["joint1", "joint2"], [(1.0, [0.0], [])], "2 joint names, but points have 1 positions"),
    ]
    name = ctrl.get_fully_qualified_name()
    for count, (joints, points, reason) in enumerate(bad, start=1):
        pub.publish(trajectory_msg(joints, 0.0, points))
        ros.spin_until(
            lambda c=count: ctrl.counters["rejected_references"] == c, DISCOVERY_TIMEOUT, "a rejection"
        )
        assert ctrl.schedule.latest is kept
        ros.spin_until(
            lambda r=reason: any(r in st.message for st in probe.statuses(name)), DISCOVERY_TIMEOUT, reason
        )


def test_a_trajectory_is_tracked_in_lockstep_as_inverse_dynamics_promises(ros):
    """book, inverse dynamics on the true state, lockstep: a quintic rest-to-rest move sent
    before the run, stamped to start at 0.2 s of sim time. The law makes the joint error
    obey ë + K_d ė + K_p e = 0 from e = 0, so θ follows θ_d(t) (to the 1 ms hold)."""
    from trajectory_msgs.msg import JointTrajectory

    from flexlink_control.reference.trajectory import Trajectory, quintic_rest_to_rest

    ctrl = ros.add(InverseDynamicsNode, {**BOOK_ID, "setpoint": [0.0, 0.0], "use_sim_time": True})
    pub = ctrl.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    want = quintic_rest_to_rest(0.2, np.zeros(2), np.array([0.5, -0.3]), 1.0)
    msg = trajectory_msg(["joint1", "joint2"], 0.2, [(1.0, [0.5, -0.3], [0.0, 0.0])])
    msg.points[0].accelerations = [0.0, 0.0]
    pub.publish(msg)
    ros.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), DISCOVERY_TIMEOUT, "the trajectory")
    probe = ros.add(Probe, lockstep=True)
    sim = ros.add(
        SimulatorNode,
        {"preset": "book", "mode": "lockstep", "duration": 1.5, "start_subscribers": all_sim_topics()},
    )
    ros.spin_until(lambda: sim.done, 60.0, "the simulator to finish")
    ros.spin_until(lambda: len(probe.got[topics.JOINT_STATES]) > 1500, DISCOVERY_TIMEOUT, "the last step")
    states = probe.got[topics.JOINT_STATES]
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in states])
    theta = np.array([m.position for m in states])
    desired = np.array([want.sample(tk).theta for tk in t])
    assert np.abs(desired[-1] - [0.5, -0.3]).max() < 1e-12
    assert np.abs(theta - desired).max() < 1e-3  # 4.4e-4 measured
    assert np.abs(theta[-1] - [0.5, -0.3]).max() < 2e-4  # 8e-5 measured
    # every command says what it followed: θ_d, θ̇_d of the move at the stamp it answers
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) > 1500, DISCOVERY_TIMEOUT, "the commands")
    for cmd in probe.got[topics.JOINT_COMMAND]:
        ref = want.sample(cmd.header.stamp.sec + 1e-9 * cmd.header.stamp.nanosec)
        np.testing.assert_allclose(cmd.position, ref.theta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cmd.velocity, ref.theta_dot, rtol=0, atol=1e-12)


def test_controller_on_sim_time_waits_for_a_late_command_subscriber_without_deadlock(ros):
    """Lockstep, controller on sim time: step 0's answer is held until the second command
    subscriber matches; the wait must not depend on /clock, which waits for the answer."""
    ctrl = ros.add(InverseDynamicsNode, {**BOOK_ID, "use_sim_time": True})
    sim = ros.add(SimulatorNode, {"preset": "book", "mode": "lockstep", "duration": 0.05})
    ros.spin_until(lambda: ctrl.io.gate.pending is not None, DISCOVERY_TIMEOUT, "the held answer")
    assert sim.counters["steps"] == 0
    late = ros.add(Probe, lockstep=True)
    ros.spin_until(lambda: sim.done, DISCOVERY_TIMEOUT, "the run after the late subscriber")
    ros.spin_until(lambda: len(late.got[topics.JOINT_COMMAND]) == 51, DISCOVERY_TIMEOUT, "every command")


def test_an_unanswered_lockstep_step_is_re_sent_and_recorded_once(ros, tmp_path):
    """Lockstep, step 0 unanswered for lockstep_resend_s: the simulator sends step 0 again
    (the same messages), the estimator answers the repeated stamp with its estimate again,
    and the recorder keeps one copy of each. Then the answer comes and the run goes on, one
    message per step on every topic of the bag."""
    from flexlink_estimation.node.estimator_node import EstimatorNode
    from flexlink_msgs_py.bag.reader import read_run
    from flexlink_msgs_py.bag.recorder_node import RecorderNode

    probe = ros.add(Probe, lockstep=True)
    got = probe.got
    probe.create_subscription(
        JointState, topics.STATE_ESTIMATE, got[topics.STATE_ESTIMATE].append, qos.state_qos(True)
    )
    rec = ros.add(RecorderNode, {"bag": str(tmp_path / "bag"), "mode": "lockstep", "use_sim_time": True})
    ros.add(EstimatorNode, {"preset": "book", "mode": "lockstep", "lockstep_output_subscribers": 2})
    sim = ros.add(
        SimulatorNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "duration": 0.003,
            "lockstep_resend_s": 0.3,
            "start_subscribers": [*all_sim_topics(2), "joint_states=3"],
        },
    )
    ros.spin_until(lambda: len(got[topics.JOINT_STATES]) == 1, DISCOVERY_TIMEOUT, "step 0")
    ros.spin_until(lambda: len(got[topics.JOINT_STATES]) == 2, DISCOVERY_TIMEOUT, "step 0 again")
    ros.spin_until(lambda: len(got[topics.STATE_ESTIMATE]) == 2, DISCOVERY_TIMEOUT, "its estimate again")
    assert got[topics.JOINT_STATES][1] == got[topics.JOINT_STATES][0]
    assert got[topics.STATE_ESTIMATE][1] == got[topics.STATE_ESTIMATE][0]
    assert sim.counters["lockstep_resends"] >= 1
    assert sim.counters["steps"] == 0
    for k in range(4):  # answer steps 0..3 (the last answer ends the run)
        ros.spin_until(
            lambda k=k: sim.lockstep_stepping.awaiting and sim.sim.step_index == k,
            DISCOVERY_TIMEOUT,
            "a step",
        )
        probe.commands.publish(convert.effort_command(np.zeros(2)))
    ros.spin_until(lambda: sim.done, DISCOVERY_TIMEOUT, "the end")
    ros.spin_until(lambda: rec.counts.get(topics.STATE_ESTIMATE) == 4, DISCOVERY_TIMEOUT, "the last estimate")
    rec.close()
    assert rec.repeats_dropped >= 2  # step 0's joint_states and estimate at least
    run = read_run(tmp_path / "bag")
    for topic in (topics.JOINT_STATES, topics.TRUE_STATE, topics.STATE_ESTIMATE, topics.CLOCK):
        assert run.topics[topic] == 4, (topic, run.topics)
    assert run.topics[topics.EFFORT_COMMANDS] == 4


def test_lockstep_takes_only_the_answer_stamped_with_the_step_out(ros):
    """A joint_command stamped with another step's stamp is never applied (stale_commands);
    the one with the stamp of the step out advances the arm."""
    probe = ros.add(Probe, lockstep=True)
    command = probe.create_publisher(JointState, topics.JOINT_COMMAND, qos.LOCKSTEP_QOS)
    sim = ros.add(SimulatorNode, {"preset": "book", "mode": "lockstep", "duration": 0.002})
    ros.spin_until(lambda: sim.lockstep_stepping.awaiting, DISCOVERY_TIMEOUT, "step 0")
    for stamp, tau in [(5_000_000, [9.0, 9.0]), (0, [0.1, 0.2])]:  # a wrong stamp, then step 0's
        command.publish(JointState(name=["joint1", "joint2"], effort=tau, header=stamp_header(stamp)))
    ros.spin_until(lambda: sim.sim.step_index == 1, DISCOVERY_TIMEOUT, "step 1")
    assert sim.counters["stale_commands"] == 1
    np.testing.assert_array_equal(sim.sim.applied_effort, [0.1, 0.2])
    command.publish(JointState(name=["joint1", "joint2"], effort=[7.0, 7.0], header=stamp_header(0)))
    ros.spin_until(lambda: sim.counters["stale_commands"] == 2, DISCOVERY_TIMEOUT, "the repeated answer")
    assert sim.sim.step_index == 1  # an answer to step 0 does not advance step 1
    assert sim.status_values()["dropped_by_node"] == "/probe stale 2"  # counted for its publisher
    command.publish(JointState(name=["joint1", "joint2"], effort=[0.3, 0.4], header=stamp_header(1_000_000)))
    ros.spin_until(lambda: sim.sim.step_index == 2, DISCOVERY_TIMEOUT, "step 2")
    np.testing.assert_array_equal(sim.sim.applied_effort, [0.3, 0.4])


def stamp_header(stamp_ns: int):
    from std_msgs.msg import Header

    return Header(stamp=convert.ns_to_time(stamp_ns))


def test_a_controller_can_drive_the_arm_over_ros2_control_s_effort_topic(ros):
    """command_topic: effort_controller/commands (unstamped Float64MultiArray), as for a
    ros2_control JointGroupEffortController: the lockstep run completes on it."""
    probe, sim = run_lockstep(
        ros, 0.05, {"preset": "book"}, {**BOOK_ID, "command_topic": topics.EFFORT_COMMANDS}
    )
    assert len(probe.got[topics.EFFORT_COMMANDS]) == 51
    assert probe.got[topics.JOINT_COMMAND] == []
    assert sim.counters["stale_commands"] == 0
    assert sim.counters["unexpected_commands"] == 0


def test_a_move_given_as_parameters_is_followed_from_the_arm_in_lockstep(ros):
    """The experiment's way to describe a move: ``move_duration`` (and ``move_start``) on
    the controller. From rest at 0, the set-point is reached along the quintic that starts
    at 0.2 s of sim time; inverse dynamics keeps θ on it (as with a joint_reference)."""
    from flexlink_control.reference.trajectory import quintic_rest_to_rest

    ctrl = {**BOOK_ID, "setpoint": [0.5, -0.3], "move_duration": 1.0, "move_start": 0.2}
    probe, _ = run_lockstep(ros, 1.5, {"preset": "book"}, ctrl)
    states = probe.got[topics.JOINT_STATES]
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in states])
    theta = np.array([m.position for m in states])
    want = quintic_rest_to_rest(0.2, np.zeros(2), np.array([0.5, -0.3]), 1.0)
    desired = np.array([want.sample(tk).theta for tk in t])
    assert np.abs(theta[t < 0.2]).max() < 1e-9  # held at the start until the move
    assert np.abs(theta - desired).max() < 1e-3


@pytest.mark.realtime
def test_a_trajectory_stamped_zero_is_followed_in_real_time_from_its_receipt(ros):
    """Real time (wall-clock stamps): a 0.5 s quintic to (0.3, -0.2) stamped 0 starts at
    the controller's newest input time and the arm gets there (inverse dynamics on truth)."""
    from trajectory_msgs.msg import JointTrajectory

    from flexlink_control.reference.trajectory import Trajectory

    ctrl = ros.add(
        InverseDynamicsNode,
        {
            "preset": "book",
            "mode": "realtime",
            "state_source": "truth",
            "kp": [10.5, 15.5],
            "kd": [10.9, 15.0],
        },
    )
    sim = ros.add(SimulatorNode, {"preset": "book", "mode": "realtime", "rate_hz": 200.0})
    ros.spin_until(lambda: ctrl.counters["commands"] > 20, DISCOVERY_TIMEOUT, "the loop to run")
    pub = ctrl.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    msg = trajectory_msg(["joint1", "joint2"], 0.0, [(0.5, [0.3, -0.2], [0.0, 0.0])])
    msg.points[0].accelerations = [0.0, 0.0]
    pub.publish(msg)
    ros.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), DISCOVERY_TIMEOUT, "the trajectory")
    traj = ctrl.schedule.latest
    assert abs(traj.start - ctrl.reference_time) < 0.1  # started on receipt, on the stamps' clock
    ros.spin_until(
        lambda: np.abs(sim.sim.x[:2] - [0.3, -0.2]).max() < 1e-3, DISCOVERY_TIMEOUT, "the arm at the target"
    )
