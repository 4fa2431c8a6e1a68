"""Faults of a running suite, injected into real node processes over DDS:
a controller or the estimator killed with SIGKILL mid-run in real time.

The nodes run as separate processes in the test's own ROS domain; the test's probe
node watches what the arm receives (joint_states' effort is the applied torque) and
the simulator's diagnostics."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from probe import Probe
from ros_harness import DISCOVERY_TIMEOUT, RosHarness
from sensor_msgs.msg import JointState

from flexlink_control.suite import wiring as suite
from flexlink_control.suite.experiment import load_experiment
from flexlink_control.suite.registry import NODES
from flexlink_msgs_py import qos, topics

pytestmark = pytest.mark.realtime  # tier (tests/conftest.py): wall-clock behaviour

ROOT = Path(__file__).resolve().parents[2]

START_TIMEOUT = 30.0  # a node process imports numpy, scipy and rclpy, then discovers


class Suite:
    """Node processes started from an experiment's parameters (as launch.py would), each
    startable and killable on its own: launch.py itself stops the suite when a child dies."""

    def __init__(self, ros: RosHarness, experiment: str, tmp: Path):
        exp = load_experiment(ROOT / "experiments" / f"{experiment}.yaml")
        self.params = suite.node_parameters(exp, lockstep=False, bag=None, storage="mcap")
        self.params["simulator"]["duration"] = 0.0  # run until stopped
        # the transport launch.py gives a suite (UDP unless the caller set one): without it
        # the node processes ran over shared memory, where a killed controller can freeze
        # the simulator for 1.0 s (a CI run failed so: zero torque after 1.054 s)
        self.env = {
            **{k: v for k, v in suite.TRANSPORT_ENV.items() if k not in os.environ},
            **os.environ,
            "ROS_DOMAIN_ID": str(ros.domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        }
        self.tmp = tmp
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, node: str, **overrides: object) -> subprocess.Popen[bytes]:
        file = self.tmp / f"{node}.yaml"
        file.write_text(
            yaml.safe_dump({"/**": {"ros__parameters": {**self.params.get(node, {}), **overrides}}})
        )
        cmd = [
            sys.executable,
            "-m",
            NODES[node].module,
            "--ros-args",
            "-r",
            f"__node:={node}",
            "--params-file",
            str(file),
        ]
        proc = subprocess.Popen(cmd, env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.procs[node] = proc
        return proc

    def kill(self, node: str) -> None:
        self.procs[node].send_signal(signal.SIGKILL)
        self.procs[node].wait(timeout=10)

    def stop_all(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


class Arm:
    """What the arm receives: (stamp, effort) of each joint_states, so times are the
    simulator's, not the probe's. Real-time stamps are the wall clock at step 0 plus the
    simulated time: they lag the wall clock when the simulator falls behind (a loaded CI
    machine: seconds), so "after the kill" is read on the stamps (:meth:`newest_ns`),
    never on this process's wall clock."""

    def __init__(self, ros: RosHarness):
        self.ros = ros
        self.probe = ros.add(Probe, lockstep=False)
        self.samples: list[tuple[float, np.ndarray]] = []
        self.states: list[np.ndarray] = []
        self._scanned = 0
        self.probe.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, qos.state_qos(False))
        self.probe.create_subscription(JointState, topics.TRUE_STATE, self._on_truth, qos.state_qos(False))

    def _on_joints(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.samples.append((stamp, np.array(msg.effort)))
        self.newest = (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, stamp)

    def newest_ns(self) -> int:
        """The newest joint_states stamp [ns] received: the simulator's clock, as seen here."""
        return self.newest[0]

    def newest_s(self) -> float:
        """:meth:`newest_ns` in seconds, as the samples give it."""
        return self.newest[1]

    def _on_truth(self, msg: JointState) -> None:
        self.states.append(np.array(msg.position))

    def wait_for_torque(self, nonzero: bool, timeout: float, after: float = 0.0) -> float:
        """Stamp [s, wall clock] of the first joint_states stamped after ``after`` whose
        effort is (non)zero; each sample is looked at once."""
        self._scanned = 0 if after else self._scanned
        found: list[float] = []

        def seen() -> bool:
            while self._scanned < len(self.samples):
                t, effort = self.samples[self._scanned]
                self._scanned += 1
                if t >= after and bool(np.any(effort != 0.0)) == nonzero:
                    found.append(t)
                    return True
            return False

        self.ros.spin_until(seen, timeout, f"{'non-zero' if nonzero else 'zero'} applied torque")
        return found[0]

    def warnings(self, text: str) -> list[str]:
        return [s.message for s in self.probe.statuses() if text in s.message]


@pytest.fixture
def suite_factory(ros, tmp_path) -> Iterator:
    suites: list[Suite] = []

    def make(experiment: str) -> Suite:
        suites.append(Suite(ros, experiment, tmp_path))
        return suites[-1]

    try:
        yield make
    finally:
        for s in suites:
            s.stop_all()


def test_a_killed_controller_zeroes_the_torque_within_the_watchdog_and_a_new_one_takes_over(
    ros, suite_factory
):
    arm = Arm(ros)
    suite = suite_factory("seed_5_2_5_1_inverse_dynamics")
    suite.start("simulator")
    suite.start("inverse_dynamics_controller")
    arm.wait_for_torque(nonzero=True, timeout=START_TIMEOUT)
    timeout = float(suite.params["simulator"].get("command_timeout", 0.05))
    dt = 1.0 / float(suite.params["simulator"]["rate_hz"])
    commands = arm.probe.got[topics.JOINT_COMMAND]
    ros.spin_until(lambda: len(commands) > 20, DISCOVERY_TIMEOUT, "the probe's commands")
    suite.kill("inverse_dynamics_controller")  # waited for: no answer is published later
    ros.spin_until(_quiet(commands, 0.5), 10.0, "the last answers")  # they reach the probe too
    dead_at = max(c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec for c in commands)
    zero_at = arm.wait_for_torque(nonzero=False, timeout=5.0, after=dead_at)
    # The safety property, in the simulator's own steps (its stamps): the held command is
    # zeroed once the state it answers is command_timeout old in the arm's time, dt per
    # step (flexlink_sim.simulation.stepping), so at most timeout / dt of the states after
    # the last one the controller answered carry its torque, and none after the first
    # zero. Not a wall-clock bound: when the simulator's process itself stalls (DDS at the
    # kill froze it for 1.0 s over shared memory, once for 1.003 s over UDP in CI:
    # docs/reliability.md), the arm stands still with it.
    torqued = [t for t, effort in arm.samples if t > dead_at and np.any(effort != 0.0)]
    assert len(torqued) <= round(timeout / dt), (len(torqued), zero_at - dead_at)
    after_zero = [t for t in torqued if t >= zero_at]
    # (a CI run once saw a torque after the first zero, and said no more: what the arm got
    # from just before the zero on, in reception order, [s after the last answer, effort])
    window = [(round(t - dead_at, 4), e.tolist()) for t, e in arm.samples if t >= zero_at - 3 * dt]
    assert not after_zero, (zero_at - dead_at, window[:40], arm.warnings("")[-10:])
    ros.spin_until(lambda: arm.warnings("watchdog: no command"), DISCOVERY_TIMEOUT, "the watchdog's WARN")
    # with zero torque the arm coasts and its structural damping acts: it stays bounded
    ros.spin_for(1.0)
    later = np.array(arm.states[-500:])
    assert np.all(np.isfinite(later))
    assert np.abs(later).max() < 10.0
    restarted_at = arm.newest_s()
    suite.start("inverse_dynamics_controller")
    arm.wait_for_torque(nonzero=True, timeout=START_TIMEOUT, after=restarted_at)
    ros.spin_until(lambda: arm.warnings("commands are back"), DISCOVERY_TIMEOUT, "the watchdog's recovery")


def test_a_killed_estimator_stops_the_controller_that_uses_its_estimate(ros, suite_factory):
    """Sliding mode on the estimate answers new estimates only: with the estimator gone it
    commands nothing (no stale estimate is reused), and the simulator's watchdog zeroes
    the torque."""
    arm = Arm(ros)
    suite = suite_factory("seed_5_3_4_2_sliding_mode")
    suite.start("simulator")
    suite.start("estimator")
    suite.start("sliding_mode_controller")
    arm.wait_for_torque(nonzero=True, timeout=START_TIMEOUT)
    # the probe's own command subscription is live (DDS repairs a late reader's history)
    ros.spin_until(lambda: len(arm.probe.got[topics.JOINT_COMMAND]) > 20, DISCOVERY_TIMEOUT, "commands")
    killed_at = arm.newest_s()  # on the simulator's clock
    suite.kill("estimator")
    arm.wait_for_torque(nonzero=False, timeout=5.0, after=killed_at)
    # answers to estimates still in flight at the kill may arrive after the zero torque (a
    # loaded machine delivered 2 more); then the commands stop: none for 1 s, within 10 s
    got = arm.probe.got[topics.JOINT_COMMAND]
    ros.spin_until(_quiet(got, 1.0), 10.0, "the commands to stop")
    stamps = [(c.header.stamp.sec, c.header.stamp.nanosec) for c in got]
    assert len(set(stamps)) == len(stamps)  # each answers an estimate of its own: none reused


def test_a_killed_estimator_leaves_the_energy_controller_commanding(ros, suite_factory):
    """The energy law reads joint_states and strain itself: killing the estimator beside
    it changes nothing. After the kill the controller goes on answering the simulator's
    new states (stamps after the kill, each answered once) and its torque is applied. How
    many commands a wall second holds, and whether a loaded machine's stall trips the
    watchdog, are not this test's: a CI run whose other worker loaded both cores got 2
    commands in the second after the kill."""
    arm = Arm(ros)
    suite = suite_factory("deluca_energy")
    suite.start("simulator")
    suite.start("estimator", preset="deluca", mode="realtime", rate_hz=1000.0, use_sim_time=False)
    suite.start("energy_controller")
    arm.wait_for_torque(nonzero=True, timeout=START_TIMEOUT)
    ros.spin_until(lambda: len(arm.probe.got[topics.JOINT_COMMAND]) > 20, DISCOVERY_TIMEOUT, "commands")
    ros.spin_until(
        lambda: arm.probe.statuses("/estimator") != [], DISCOVERY_TIMEOUT, "the estimator's diagnostics"
    )
    killed_at_ns = arm.newest_ns()  # on the simulator's clock
    suite.kill("estimator")
    got = arm.probe.got[topics.JOINT_COMMAND]
    before = len(got)

    def after_kill() -> list[int]:
        stamps = [c.header.stamp.sec * 10**9 + c.header.stamp.nanosec for c in got[before:]]
        return [s for s in stamps if s > killed_at_ns]

    ros.spin_until(lambda: len(after_kill()) >= 300, 30.0, "300 answers to states after the kill")
    fresh = after_kill()
    assert len(set(fresh)) == len(fresh)  # each answers a state of its own
    ros.spin_until(lambda: bool(np.any(arm.samples[-1][1] != 0.0)), 10.0, "its torque applied")


def _quiet(messages: list, seconds: float) -> Callable[[], bool]:
    """A condition: nothing was added to ``messages`` for ``seconds`` of this process's time."""
    seen = {"count": len(messages), "since": time.monotonic()}

    def quiet() -> bool:
        if len(messages) != seen["count"]:
            seen.update(count=len(messages), since=time.monotonic())
        return time.monotonic() - seen["since"] >= seconds

    return quiet


def _status_values(probe: Probe, name: str) -> dict[str, str]:
    statuses = probe.statuses(name)
    return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}


def test_bad_commands_from_another_process_are_rejected_counted_and_never_applied(ros, suite_factory):
    from std_msgs.msg import Float64MultiArray

    from flexlink_msgs_py.codec import convert

    arm = Arm(ros)
    suite = suite_factory("seed_5_2_5_1_inverse_dynamics")
    # a simulator on its own, commanded by this test's probe: the first node to command holds
    # the claim (the suite's own would take commands only from a hand-over controller)
    suite.start("simulator", command_timeout=1.0, command_source="")
    ros.spin_until(lambda: arm.probe.commands.get_subscription_count() >= 1, START_TIMEOUT, "the simulator")
    # the valid command every 20 ms, as a controller would (a command_timeout is at most
    # 1 s, shorter than the wait for the rejections on /diagnostics); resent also because
    # discovery is not symmetric: the first ones may reach nobody
    valid = convert.effort_command(np.array([0.1, 0.2]))
    commanding = arm.probe.create_timer(0.02, lambda: arm.probe.commands.publish(valid))
    ros.spin_until(
        lambda: bool(arm.samples) and list(arm.samples[-1][1]) == [0.1, 0.2],
        START_TIMEOUT,
        "the valid command applied",
    )
    for data in ([np.nan, 0.0], [0.0, np.inf], [1.0], [], [1.0, 2.0, 3.0]):
        arm.probe.commands.publish(Float64MultiArray(data=data))
    ros.spin_until(
        lambda: _status_values(arm.probe, "/simulator").get("rejected_commands") == "5",
        DISCOVERY_TIMEOUT,
        "five rejections on /diagnostics",
    )
    assert arm.warnings("rejected command")
    ros.spin_for(0.05)
    assert list(arm.samples[-1][1]) == [0.1, 0.2]  # the last valid command is still applied
    commanding.cancel()
    arm.probe.commands.publish(convert.effort_command(np.array([1e9, -1e9])))
    ros.spin_until(lambda: list(arm.samples[-1][1]) == [100.0, -100.0], DISCOVERY_TIMEOUT, "saturation")


def test_bad_measurements_from_another_process_never_give_a_non_finite_estimate(ros, suite_factory):
    from flexlink_msgs_py.codec import convert

    arm = Arm(ros)
    estimates: list[np.ndarray] = []
    arm.probe.create_subscription(
        JointState,
        topics.STATE_ESTIMATE,
        lambda m: estimates.append(np.array(m.position)),
        qos.state_qos(False),
    )
    measurements = arm.probe.create_publisher(JointState, topics.JOINT_STATES, qos.state_qos(False))
    suite = suite_factory("seed_5_3_4_1_inverse_dynamics_kf")
    # the probe stands in for the simulator: this estimator takes joint_states from anyone,
    # as one run by hand does (the launcher pins them to the simulator: test_input_pinning.py)
    suite.start("estimator", measurements="joints", input_sources=[""])
    ros.spin_until(lambda: measurements.get_subscription_count() >= 1, START_TIMEOUT, "the estimator")

    def joints(k: int, position=(0.0, 0.0), names=("joint1", "joint2")) -> JointState:
        return convert.joint_state(k * 1_000_000, list(names), np.array(position), np.zeros(2), np.zeros(2))

    sent = [0]

    def estimated() -> bool:  # new stamps until one is answered: discovery is not symmetric
        sent[0] += 1
        measurements.publish(joints(sent[0], (0.01 * sent[0], 0.0)))
        ros.spin_for(0.05)
        return len(estimates) >= 3

    ros.spin_until(estimated, START_TIMEOUT, "three estimates")
    k = sent[0]
    for bad in (
        joints(k + 1, (np.nan, 0.0)),
        joints(k + 1, names=("joint2", "jointX")),
        joints(k),
        joints(k - 1),
    ):
        measurements.publish(bad)
        ros.spin_for(0.02)  # best effort: one at a time
    measurements.publish(joints(k + 10**6))  # a forward jump of 1000 s
    ros.spin_until(
        lambda: _status_values(arm.probe, "/estimator").get("time_jumps") == "2",
        DISCOVERY_TIMEOUT,
        "the backwards stamp and the forward gap on /diagnostics",
    )
    values = _status_values(arm.probe, "/estimator")
    assert values["rejected_measurements"] == "2"
    assert values["duplicates"] == "1"
    assert all(np.all(np.isfinite(e)) for e in estimates)
