"""The controller nodes (the built-in four and the example plugin) as managed nodes, in
lockstep with the simulator, in-process.

Each node is checked against its pure law fed the same measurements in the same order:
the node adds nothing but transport, joining, saturation and lifecycle.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import State
from probe import Probe, all_sim_topics
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import DISCOVERY_TIMEOUT

from flexlink_control.laws.protocol import Reference, Sample
from flexlink_control.node import spec as controller_spec
from flexlink_control.suite.registry import CONTROLLERS
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_sim.node.simulator_node import SimulatorNode

WALL = {
    "contact_point": [0.8, 0.0],
    "contact_normal": [1.0, 0.0],
    "contact_stiffness": 1000.0,
}
# per controller: preset, simulator parameters, controller parameters
POLICY_FILE = Path(__file__).resolve().parents[2] / "experiments" / "policies" / "deluca_ars_linear.npz"
CASES = {
    "inverse_dynamics": ("deluca", {}, {"setpoint": [0.2, 0.3]}),
    "sliding_mode": ("book", {}, {"setpoint": [1.0, 1.4], "boundary": "tanh", "lam": [2.0, 2.0]}),
    "energy": ("book", {}, {"setpoint": [1.0, 1.4]}),
    "force": (
        "deluca",
        {"contact_enabled": True, "contact_damping": 2.0, "initial_positions": [0.8, -1.6], **WALL},
        {"force_setpoint": 0.5, **WALL},
    ),
    # the example plugin (examples/flexlink_example_pd), hosted by the generic plugin node
    "example_pd": ("deluca", {}, {"setpoint": [0.2, 0.3], "kp": [0.5, 0.05], "kd": [0.3, 0.01]}),
    # the baselines (flexlink_control.laws.baselines); joint PD with its strain-rate damping on
    "joint_pd": (
        "deluca",
        {},
        {"setpoint": [0.2, 0.3], "kp": [1.9, 0.3], "kd": [1.5, 0.08], "ks": [0.01, 0.001]},
    ),
    "lqr": ("deluca", {}, {"setpoint": [0.2, 0.3]}),
    # the identification signal (flexlink_control.laws.excitation): the multisine on its PD hold
    "excitation": ("deluca", {}, {"setpoint": [0.0, 0.0], "amplitude": [0.3, 0.03], "ramp": 0.1}),
    # a learned policy (flexlink_control.laws.policy), the one experiments/deluca_policy.yaml runs
    "policy": (
        "deluca",
        {},
        {
            "setpoint": [0.2, 0.25],
            "policy": "flexlink_control.laws.policy:LinearPolicy",
            "policy_file": str(
                Path(__file__).resolve().parents[2] / "experiments/policies/deluca_ars_linear.npz"
            ),
            "max_effort": [1.0, 1.0],
        },
    ),
}


def node_class(name: str):
    info = CONTROLLERS[name]
    return getattr(importlib.import_module(info.module), info.cls)


def add_controller(ros, name: str, preset: str, params: dict, **extra):
    base = {"preset": preset, "mode": "lockstep", "state_source": "truth", "lockstep_command_subscribers": 2}
    base["controller"] = name
    return ros.add(node_class(name), {**base, **params, **extra})


def add_simulator(ros, preset: str, params: dict, duration: float) -> SimulatorNode:
    return ros.add(
        SimulatorNode,
        {
            "preset": preset,
            "mode": "lockstep",
            "duration": duration,
            "start_subscribers": all_sim_topics(),
            **params,
        },
    )


def samples(probe: Probe, node, inputs: frozenset[str]) -> list[Sample]:
    """What the controller saw, rebuilt from the probe's copy of the simulator's topics."""
    n = node.model.n_links
    out = []
    if "state" in inputs:
        for msg in probe.got[topics.TRUE_STATE]:
            s = convert.read_joint_state(msg, names.coordinate_names(node.model.params.modes_per_link))
            out.append(Sample.from_state(s.stamp_ns * 1e-9, s.position, s.velocity, n))
        return out
    strain = {
        convert.time_to_ns(m.header.stamp): convert.read_joint_state(m, node.strain_gauges())
        for m in probe.got[topics.STRAIN]
    }
    for msg in probe.got[topics.JOINT_STATES]:
        s = convert.read_joint_state(msg, names.joint_names(n))
        w = strain.get(s.stamp_ns)
        out.append(
            Sample(
                s.stamp_ns * 1e-9,
                s.position,
                s.velocity,
                strain=None if w is None else w.position,
                strain_rate=None if w is None else w.velocity,
            )
        )
    return out


def law_commands(node, sample_list: list[Sample]) -> np.ndarray:
    """A fresh law with the node's gains, fed the samples in order, saturated as the node does."""
    law = node.make_law(controller_spec.make_gains(node.controller, node.params.values))
    reference = Reference.setpoint(np.array(node.params["setpoint"]))
    limit = np.array(node.params["max_effort"])
    tau = [np.clip(law.compute(s, reference).tau, -limit, limit) for s in sample_list]
    return np.array(tau)


def commands(probe: Probe) -> np.ndarray:
    return np.array([list(m.effort) for m in probe.got[topics.JOINT_COMMAND]])


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_each_controller_answers_every_step_once_with_its_law(ros, name):
    preset, sim_params, ctrl_params = CASES[name]
    probe = ros.add(Probe, lockstep=True)
    ctrl = add_controller(ros, name, preset, ctrl_params)
    sim = add_simulator(ros, preset, sim_params, 0.3)
    ros.spin_until(lambda: sim.done, 60.0, "the simulator to finish")
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) > 300, DISCOVERY_TIMEOUT, "the last answer")
    assert ctrl.lifecycle_state[0] == State.PRIMARY_STATE_ACTIVE
    seen = samples(probe, ctrl, CONTROLLERS[name].inputs)
    got = commands(probe)
    assert len(seen) == len(got) == 301  # one answer per step, none twice
    assert sim.counters["unexpected_commands"] == 0
    np.testing.assert_allclose(got, law_commands(ctrl, seen), rtol=1e-12, atol=1e-15)
    assert np.abs(got).max() > 0.0


def test_an_inactive_controller_commands_nothing_and_activation_answers_the_pending_step(ros):
    preset, sim_params, ctrl_params = CASES["inverse_dynamics"]
    probe = ros.add(Probe, lockstep=True)
    ctrl = add_controller(ros, "inverse_dynamics", preset, ctrl_params, initial_state="inactive")
    sim = add_simulator(ros, preset, sim_params, 0.05)
    ros.spin_until(
        lambda: ctrl.inputs is not None and ctrl.inputs.latest is not None,
        DISCOVERY_TIMEOUT,
        "the first state at the controller",
    )
    # nothing can answer it: the simulator holds step 0
    ros.spin_for(0.3)
    assert sim.counters["steps"] == 0
    assert probe.got[topics.JOINT_COMMAND] == []
    assert ctrl.lifecycle_state[0] == State.PRIMARY_STATE_INACTIVE
    ctrl.trigger_activate()
    ros.spin_until(lambda: sim.done, 30.0, "the simulator to finish")
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) > 50, DISCOVERY_TIMEOUT, "the last answer")
    assert len(probe.got[topics.JOINT_COMMAND]) == 51
    assert sim.counters["unexpected_commands"] == 0


SWITCHES = [
    ("inverse_dynamics", "sliding_mode", "book"),
    ("sliding_mode", "energy", "book"),
]


@pytest.mark.parametrize("order", ["stop_then_start", "start_then_stop"])
@pytest.mark.parametrize(("first", "second", "preset"), SWITCHES)
def test_switch_mid_run_in_lockstep_loses_no_step_and_starts_the_new_law_fresh(
    ros, first, second, preset, order
):
    """The first controller answers steps 0..K−1, the second K..end: every step exactly
    once, each command equal to its own law's (the second one reset at K), so the
    torque jump at K is exactly the difference of the two laws at that state."""
    params = {"setpoint": [1.0, 1.4]}
    probe = ros.add(Probe, lockstep=True)
    old = add_controller(ros, first, preset, params)
    new = add_controller(ros, second, preset, params, initial_state="inactive")
    sim = add_simulator(ros, preset, {}, 0.6)
    ros.spin_until(lambda: sim.counters["steps"] >= 300, 60.0, "300 steps")
    if order == "stop_then_start":
        old.trigger_deactivate()
        new.trigger_activate()
    else:  # what switch_controller.py does: the new one holds until the old one's status says stopped
        new.trigger_activate()
        old.trigger_deactivate()
    switch = old.ledger.last_answered
    ros.spin_until(lambda: sim.done, 60.0, "the simulator to finish")
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) > 600, DISCOVERY_TIMEOUT, "the last answer")
    assert sim.counters["unexpected_commands"] == 0
    assert new.counters["double_answers"] == 0
    got = commands(probe)
    assert len(got) == 601
    k = round(switch * 1e-6)  # stamps are k ms
    assert 300 <= k + 1 <= 320
    assert old.counters["commands"] == k + 1
    assert new.counters["commands"] == 600 - k
    before = samples(probe, old, CONTROLLERS[first].inputs)[: k + 1]
    after = samples(probe, new, CONTROLLERS[second].inputs)[k + 1 :]
    np.testing.assert_allclose(got[: k + 1], law_commands(old, before), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got[k + 1 :], law_commands(new, after), rtol=1e-12, atol=1e-15)
    # the handoff is on the latched topic, so a controller started later knows it too
    assert new.ledger.handoff_stamp == switch


@pytest.mark.parametrize(
    ("name", "param", "bad"),
    [
        ("inverse_dynamics", "kp", [-1.0, 1.0]),
        ("sliding_mode", "lam", [0.0, 1.0]),
        ("sliding_mode", "boundary", "square"),
        ("sliding_mode", "phi", float("nan")),
        ("energy", "ki", [0.1]),
        ("force", "k2", [0.5, -0.05]),
        ("force", "ik_iterations", 0),
        ("force", "force_setpoint", -1.0),
        ("force", "max_effort", [1.0, 0.0]),
    ],
)
def test_invalid_runtime_parameters_are_refused_and_the_old_ones_kept(ros, name, param, bad):
    preset, _, ctrl_params = CASES[name]
    ctrl = add_controller(ros, name, preset, ctrl_params)
    before = ctrl.get_parameter(param).value
    gains_before = ctrl.law.gains
    result = ctrl.set_parameters([Parameter(param, value=bad)])[0]
    assert not result.successful
    assert param in result.reason
    assert ctrl.get_parameter(param).value == before
    assert ctrl.law.gains is gains_before


def test_gains_set_at_run_time_reach_the_law_without_a_reset(ros):
    ctrl = add_controller(ros, "energy", "book", {"setpoint": [1.0, 1.4]})
    ctrl.law.integral = np.array([0.5, 0.25])
    assert ctrl.set_parameters([Parameter("kd", value=[1.0, 2.0])])[0].successful
    np.testing.assert_array_equal(ctrl.law.gains.kd, [1.0, 2.0])
    np.testing.assert_array_equal(ctrl.law.integral, [0.5, 0.25])


def test_force_reference_sets_the_normal_force_and_bad_ones_are_refused(ros):
    preset, _, ctrl_params = CASES["force"]
    ctrl = add_controller(ros, "force", preset, {**ctrl_params, "mode": "realtime"})
    pub = ros.add(lambda **kw: Node("user", **kw))
    publisher = pub.create_publisher(WrenchStamped, topics.FORCE_REFERENCE, qos.COMMAND_QOS)
    ros.spin_until(lambda: publisher.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")

    def send(fx, fy=0.0, fz=0.0):
        msg = WrenchStamped()
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = fx, fy, fz
        publisher.publish(msg)

    send(0.8, 0.1)  # the tangential part is not controlled: the normal component is F_d
    ros.spin_until(lambda: ctrl.law.force == 0.8, DISCOVERY_TIMEOUT, "the new force")
    send(-0.2)
    send(0.3, 0.0, 1.0)
    ros.spin_until(lambda: ctrl.counters["rejected_references"] == 2, DISCOVERY_TIMEOUT, "two rejections")
    assert ctrl.law.force == 0.8


def test_unconfigured_controller_subscribes_nothing_until_configured(ros):
    ctrl = add_controller(ros, "sliding_mode", "book", {"setpoint": [1.0, 1.4]}, initial_state="unconfigured")
    assert ctrl.law is None
    assert ctrl.lifecycle_state[0] == State.PRIMARY_STATE_UNCONFIGURED
    assert ctrl.count_publishers(topics.JOINT_COMMAND) == 0
    ctrl.trigger_configure()
    assert ctrl.law is not None
    ros.spin_until(
        lambda: ctrl.count_publishers(topics.JOINT_COMMAND) == 1, DISCOVERY_TIMEOUT, "the publisher"
    )
    ctrl.trigger_cleanup()
    assert ctrl.law is None


def test_gauge_names_are_validated(ros):
    from flexlink_msgs_py.parameters.on_node import ParameterError

    with pytest.raises(ParameterError, match="strain_gauges"):
        add_controller(ros, "energy", "book", {"strain_gauges": ["link1_gauge1"]})
    assert names.gauge_names([0, 1]) == ["link1_gauge1", "link2_gauge1"]


def test_a_controller_activated_beside_an_active_one_waits_then_takes_over_with_a_warning(ros):
    """Activating without deactivating the other: the new one waits ``handoff_timeout``
    for the other to stop, then takes over with a warning. From then on both answer, which
    breaks lockstep's one answer per step; the bag shows it (more commands than states)."""
    params = {"setpoint": [1.0, 1.4]}
    probe = ros.add(Probe, lockstep=True)
    add_controller(ros, "inverse_dynamics", "book", params)
    new = add_controller(ros, "sliding_mode", "book", params, initial_state="inactive", handoff_timeout=0.3)
    sim = add_simulator(ros, "book", {}, 2.0)
    ros.spin_until(lambda: sim.counters["steps"] >= 100, 60.0, "100 steps")
    ros.spin_until(
        lambda: "/inverse_dynamics_controller" in new.ledger.peers, DISCOVERY_TIMEOUT, "the status"
    )
    new.trigger_activate()
    before = new.counters["commands"]
    ros.spin_for(0.15)
    assert new.counters["commands"] == before == 0  # still waiting for the other to stop
    ros.spin_until(lambda: new.counters["commands"] > 0, 5.0, "the take-over")
    ros.spin_until(lambda: sim.done, 60.0, "the simulator to finish")
    warnings = [s.message for s in probe.statuses("/sliding_mode_controller")]
    assert any("took over" in m for m in warnings)
    ros.spin_for(0.2)
    assert len(probe.got[topics.JOINT_COMMAND]) > len(probe.got[topics.JOINT_STATES])


@pytest.mark.parametrize("name", ["inverse_dynamics", "energy"])
def test_a_jump_of_clock_starts_the_controller_over_on_the_new_time(ros, name):
    """On sim time, /clock going back 4 s: the controller answers the new time's stamps at
    once (it would otherwise ignore every stamp older than the newest it had seen), with
    its law reset (the energy law's strain integral runs on sample times), and says so."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    preset, _, ctrl_params = CASES[name]
    probe = ros.add(Probe, lockstep=False)
    ctrl = add_controller(ros, name, preset, {**ctrl_params, "mode": "realtime", "use_sim_time": True})
    clock = probe.create_publisher(Clock, topics.CLOCK, qos.LOCKSTEP_QOS)
    inputs = {
        "state": (topics.TRUE_STATE, names.coordinate_names(ctrl.model.params.modes_per_link)),
        "joints": (topics.JOINT_STATES, names.joint_names(ctrl.model.n_links)),
        "strain": (topics.STRAIN, ctrl.strain_gauges()),
    }
    pubs = {
        kind: (probe.create_publisher(JointState, topic, qos.state_qos(False)), wanted)
        for kind, (topic, wanted) in inputs.items()
        if kind in ctrl.law.inputs
    }
    for pub in [clock, *[p for p, _ in pubs.values()]]:
        ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: ctrl.io.command_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")

    def step(t_ns: int) -> None:
        clock.publish(convert.clock(t_ns))
        ros.spin_until(lambda: ctrl.get_clock().now().nanoseconds == t_ns, DISCOVERY_TIMEOUT, "the clock")
        before = ctrl.counters["commands"]
        for pub, wanted in pubs.values():
            n = len(wanted)
            pub.publish(convert.joint_state(t_ns, wanted, np.full(n, 0.05), np.full(n, 0.01)))
        ros.spin_until(lambda: ctrl.counters["commands"] == before + 1, DISCOVERY_TIMEOUT, "the command")

    ms, s = 1_000_000, 1_000_000_000
    for k in range(5):
        step(5 * s + k * ms)
    assert ctrl.ledger.last_answered == 5 * s + 4 * ms
    step(1 * s)  # back by 4.004 s
    assert ctrl.counters["time_jumps"] == 1
    assert ctrl.ledger.last_answered == 1 * s
    step(1 * s + ms)
    assert ctrl.counters["time_jumps"] == 1
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) == 7, DISCOVERY_TIMEOUT, "the commands")
    sent = commands(probe)
    assert np.all(np.isfinite(sent))
    # from the jump on, the law starts fresh: its answers equal a new law's on the new time
    fresh = law_commands(ctrl, [_sample(ctrl, t) for t in (1 * s, 1 * s + ms)])
    np.testing.assert_allclose(sent[5:], fresh, rtol=1e-12, atol=1e-12)
    warnings = [
        st.message for st in probe.statuses(ctrl.get_fully_qualified_name()) if st.level == convert.WARN
    ]
    assert "/clock jumped back by 4.004 s (/clock from /probe): answering the new time afresh" in warnings


def _sample(ctrl, t_ns: int) -> Sample:
    """What the clock-jump test sends at t_ns, as the controller joins it."""
    n, N = ctrl.model.n_links, ctrl.model.n_coordinates
    strain = np.full(len(ctrl.strain_gauges()), 0.05) if "strain" in ctrl.law.inputs else None
    if "state" in ctrl.law.inputs:
        q, qd = np.full(N, 0.05), np.full(N, 0.01)
        return Sample(t_ns * 1e-9, q[:n], qd[:n], q=q, qd=qd, strain=strain)
    return Sample(t_ns * 1e-9, np.full(n, 0.05), np.full(n, 0.01), strain=strain)


def test_a_lockstep_controller_answers_a_re_sent_stamp_again_with_the_same_bytes(ros):
    """The simulator re-sends a step whose answer it never got; the controller sends the
    same answer again (a lost command is repaired), and computes nothing new."""
    from ros_harness import controller_node
    from sensor_msgs.msg import JointState

    InverseDynamicsNode = controller_node("inverse_dynamics")

    probe = ros.add(Probe, lockstep=True)
    params = {
        "preset": "book",
        "mode": "lockstep",
        "state_source": "truth",
        "lockstep_command_subscribers": 1,
    }
    ctrl = ros.add(InverseDynamicsNode, params)
    state = probe.create_publisher(JointState, topics.TRUE_STATE, qos.state_qos(True))
    ros.spin_until(lambda: state.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: ctrl.io.command_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    coords = names.coordinate_names([2, 2])
    msg = convert.joint_state(3_000_000, coords, np.full(6, 0.05), np.full(6, 0.01))
    state.publish(msg)
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) == 1, DISCOVERY_TIMEOUT, "the answer")
    state.publish(msg)  # the same step again
    ros.spin_until(lambda: len(probe.got[topics.JOINT_COMMAND]) == 2, DISCOVERY_TIMEOUT, "the answer again")
    first, again = probe.got[topics.JOINT_COMMAND]
    assert again == first
    assert convert.time_to_ns(first.header.stamp) == 3_000_000
    assert ctrl.counters["commands"] == 1


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_far_future_state_is_refused_and_the_controller_answers_on(ros, mode):
    """One sim/true_state stamped 2147483000 s (an attacker's, or a broken clock's): before,
    the controller answered it and then refused every real state as older than the newest
    answered, for good, while saying "running". Now it is refused on the node's own clock
    (sim time in lockstep, the wall clock in real time), counted and said, and the next
    real states are answered as before."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    lockstep = mode == "lockstep"
    probe = ros.add(Probe, lockstep=lockstep)
    extra = {"use_sim_time": True, "lockstep_command_subscribers": 1} if lockstep else {"mode": "realtime"}
    ctrl = add_controller(ros, "inverse_dynamics", "book", {"setpoint": [0.2, 0.3]}, **extra)
    coords = names.coordinate_names(ctrl.model.params.modes_per_link)
    state = probe.create_publisher(JointState, topics.TRUE_STATE, qos.state_qos(lockstep))
    clock = probe.create_publisher(Clock, topics.CLOCK, qos.LOCKSTEP_QOS)
    pubs = [state, clock] if lockstep else [state]
    for pub in pubs:
        ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    ros.spin_until(lambda: ctrl.io.command_pub.get_subscription_count() >= 1, DISCOVERY_TIMEOUT, "matching")
    N = len(coords)

    def send(t_ns: int | None, *, answered: bool = True) -> int:
        if lockstep:
            assert t_ns is not None
            clock.publish(convert.clock(t_ns))
            ros.spin_until(lambda: ctrl.get_clock().now().nanoseconds == t_ns, DISCOVERY_TIMEOUT, "the clock")
        stamp = ctrl.get_clock().now().nanoseconds if t_ns is None else t_ns
        before = ctrl.counters["commands"]
        state.publish(convert.joint_state(stamp, coords, np.full(N, 0.05), np.full(N, 0.01)))
        if answered:
            ros.spin_until(lambda: ctrl.counters["commands"] == before + 1, DISCOVERY_TIMEOUT, "the answer")
        return stamp

    ms = 1_000_000
    for k in range(3):
        send(k * ms if lockstep else None)
    far = 2_147_483_000 * 1_000_000_000
    before = ctrl.counters["future_inputs"]
    state.publish(convert.joint_state(far, coords, np.full(N, 9.0), np.full(N, 9.0)))
    ros.spin_until(lambda: ctrl.counters["future_inputs"] == before + 1, DISCOVERY_TIMEOUT, "the refusal")
    last = 0
    for k in range(3, 6):
        last = send(k * ms if lockstep else None)
    assert ctrl.counters["commands"] == 6
    assert ctrl.ledger.last_answered == last
    stamps = [convert.time_to_ns(m.header.stamp) for m in probe.got[topics.JOINT_COMMAND]]
    assert far not in stamps
    statuses = probe.statuses(ctrl.get_fully_qualified_name())
    warnings = [st.message for st in statuses if st.level == convert.WARN]
    said = [w for w in warnings if w.startswith("refused a state input stamped ")]
    assert said, warnings
    assert "s ahead of this node's clock (max_stamp_lead 1 s; 1 so far)" in said[0]
