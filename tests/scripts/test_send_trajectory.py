"""scripts/send_trajectory.py against a real controller node spun in this process."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from in_process import main_here
from rclpy.node import Node
from ros_harness import RosHarness, controller_node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexlink_control.cli import send_trajectory
from flexlink_control.reference.trajectory import Trajectory
from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.bag.reader import read_run

InverseDynamicsNode = controller_node("inverse_dynamics")

SEND = ("-m", "flexlink_control.cli.send_trajectory")
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def harness() -> Iterator[RosHarness]:
    ros = RosHarness()
    try:
        yield ros
    finally:
        ros.close()


def send(harness: RosHarness, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    """Run the script in the harness's domain while the harness spins its nodes."""
    proc = subprocess.Popen(
        [sys.executable, *SEND, "--domain-id", str(harness.domain_id), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        harness.spin_until(lambda: proc.poll() is not None, timeout, "send_trajectory to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.ros
def test_a_rest_to_rest_move_reaches_the_controller_as_a_quintic(harness):
    ctrl = harness.add(InverseDynamicsNode, {"preset": "book", "setpoint": [0.1, 0.2]})
    out = send(harness, "--to", "0.5,-0.3", "--duration", "2")
    assert out.returncode == 0, out.stderr
    assert "1 points over 2 s, starting on receipt, accepted by /inverse_dynamics_controller" in out.stdout
    harness.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), 10.0, "the trajectory")
    traj = ctrl.schedule.latest
    assert traj.kind == "quintic"
    start = traj.start  # stamp 0: the controller's newest input time (none yet: 0)
    np.testing.assert_allclose(traj.sample(start + 1.0).theta, [0.3, -0.05])  # halfway: the mean
    np.testing.assert_allclose(traj.sample(start + 2.0).theta, [0.5, -0.3])


@pytest.mark.ros
def test_an_active_and_a_standby_controller_both_accept_it(harness):
    """A suite with a standby (configured, inactive): both follow joint_reference, so a
    switch keeps the move, and the script waits for both verdicts."""
    active = harness.add(InverseDynamicsNode, {"preset": "book"})
    standby = harness.add(controller_node("sliding_mode"), {"preset": "book", "initial_state": "inactive"})
    out = send(harness, "--to", "0.5,-0.3", "--duration", "2")
    assert out.returncode == 0, out.stderr
    assert "accepted by /inverse_dynamics_controller, /sliding_mode_controller" in out.stdout
    for ctrl in (active, standby):
        assert ctrl.counters["accepted_references"] == 1
        assert isinstance(ctrl.schedule.latest, Trajectory)


@pytest.mark.ros
def test_waypoints_with_velocities_are_a_cubic(harness):
    ctrl = harness.add(InverseDynamicsNode, {"preset": "book"})
    out = send(harness, "--point", "1:0.2,0.1:0.1,0", "--point", "2:0.4,0:0,0")
    assert out.returncode == 0, out.stderr
    harness.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), 10.0, "the trajectory")
    traj = ctrl.schedule.latest
    assert traj.kind == "cubic"
    np.testing.assert_allclose(traj.sample(traj.start + 1.0).theta_dot, [0.1, 0.0])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--to", "0.5"], "--to needs --duration"),
        ([], "give --to and --duration, or --point"),
        (["--point", "1:0.2,0.1:0.1,0", "--point", "2:0.4,0"], "velocities on every point or on none"),
        (["--point", "1-0.2"], "a point is T:P1,P2"),
        (["--point", "1:0.2,0.1", "--point", "2:0.4"], "the same number of joints"),
        (["--to", "0.5,x", "--duration", "1"], "could not convert"),
    ],
)
def test_usage_errors_exit_2_with_a_message(args, message):
    out = subprocess.run(
        [sys.executable, *SEND, *args], capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr


@pytest.mark.ros
def test_without_a_controller_it_says_so_and_exits_1(harness):
    out = send(harness, "--to", "0.5,0.1", "--duration", "1", "--timeout", "1")
    assert out.returncode == 1
    assert "no controller of the suite (none on controller_handoff) within 1 s" in out.stderr


@pytest.mark.ros
def test_a_reader_that_is_no_controller_is_not_a_delivery(harness):
    """A recorder's reader of joint_reference matched first: before, the trajectory went
    out to it, "sent … to 1 subscriber(s)", exit 0, and no controller ever followed it."""
    recorder = harness.add(lambda **kw: Node("recorder", **kw))
    recorder.create_subscription(JointTrajectory, "joint_reference", lambda _m: None, 10)
    out = send(harness, "--to", "0.5,0.1", "--duration", "1", "--timeout", "2")
    assert out.returncode == 1, out.stdout
    assert "no controller of the suite" in out.stderr


@pytest.mark.ros
def test_a_trajectory_the_controller_refuses_exits_1_with_its_reason(harness):
    ctrl = harness.add(InverseDynamicsNode, {"preset": "book"})
    out = send(harness, "--point", "2:0.2,0.1", "--point", "1:0.4,0.0")  # back in time
    assert out.returncode == 1, out.stdout + out.stderr
    assert "send_trajectory: /inverse_dynamics_controller refused it: " in out.stderr
    assert ctrl.counters["rejected_references"] == 1
    assert ctrl.counters["accepted_references"] == 0
    assert not isinstance(ctrl.schedule.latest, Trajectory)  # the motion it had goes on


@pytest.mark.ros
def test_start_in_counts_on_the_suites_clock_its_joint_states_stamps(harness):
    """Lockstep's sim time is not the wall clock: the start is the newest joint_states
    stamp plus --start-in (before, the wall clock's now: the move never started)."""
    ctrl = harness.add(InverseDynamicsNode, {"preset": "book"})
    sim = harness.add(lambda **kw: Node("fake_simulator", **kw))
    states = sim.create_publisher(JointState, "joint_states", qos.state_qos(False))
    at_100_s = JointState(name=["joint1", "joint2"], position=[0.0, 0.0], velocity=[0.0, 0.0])
    at_100_s.header.stamp.sec = 100
    sim.create_timer(0.05, lambda: states.publish(at_100_s))
    out = send(harness, "--to", "0.5,-0.3", "--duration", "2", "--start-in", "1.5")
    assert out.returncode == 0, out.stderr
    assert "starting at t = 101.500 s" in out.stdout
    traj = ctrl.schedule.latest
    assert isinstance(traj, Trajectory)
    assert traj.start == pytest.approx(101.5)


@pytest.mark.parametrize(
    ("form", "mode", "count"),
    [
        ("host", "lockstep", 10),
        pytest.param("host", "realtime", 5, marks=pytest.mark.realtime),
        ("processes", "lockstep", 10),
        pytest.param("processes", "realtime", 5, marks=pytest.mark.realtime),
    ],
)
def test_every_trajectory_sent_to_a_running_suite_is_followed(harness, tmp_path, form, mode, count):
    """The suite started by launch.py with its recorder (in the host, its lockstep paced
    at real time so the run outlasts the sends; as processes, lockstep goes about as fast
    by itself), send_trajectory run ``count`` times beside it,
    each a move to its own target: every send exits 0 and every target is followed, in
    order. Before, a trajectory "sent … to 2 subscriber(s)" (the recorder among them)
    was never followed in two of three lockstep runs, and in real time the first of two
    was lost."""
    ros = harness  # its reader of joint_states is the test's clock
    domain = str(ros.domain_id)
    newest = [0.0]

    def on_joint_states(msg: JointState) -> None:
        newest[0] = max(newest[0], msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    reader_node = ros.add(Node, node_name="suite_clock")
    # best effort, the newest only: never a reader the simulator's writer must wait for
    reader_node.create_subscription(JointState, topics.JOINT_STATES, on_joint_states, qos.SENSOR_QOS)
    bag = tmp_path / "bag"
    paced = ["--lockstep"] if mode == "lockstep" else []
    paced += ["--lockstep-speed", "1"] if mode == "lockstep" and form == "host" else []
    experiment = ROOT / "experiments" / "deluca_inverse_dynamics.yaml"
    suite = subprocess.Popen(
        [
            *(sys.executable, "-m", "flexlink_control.cli.launch", str(experiment), *paced),
            *("--form", form, "--duration", "120", "--bag", str(bag), "--domain-id", domain),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        # as at a terminal: a shell without job control (CI's background jobs) starts it
        # with SIGINT ignored, and the Ctrl-C below would then not stop it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    printed: list[str] = []
    reader = threading.Thread(target=lambda: printed.extend(suite.stdout or []), daemon=True)
    reader.start()

    def wait_for_clock(t: float) -> None:
        """Until the suite's own clock (its joint_states stamps) passes ``t``: the time a
        trajectory ends is the suite's, and a machine under load slows that clock, not the
        sends (a CI run at 0.49× real time took the next trajectory before the last had
        ended)."""
        deadline = time.monotonic() + 60
        while newest[0] < t and suite.poll() is None and time.monotonic() < deadline:
            ros.spin_for(0.02)

    targets = [(0.2 + 0.05 * k, 0.3 - 0.04 * k) for k in range(count)]
    try:
        for k, target in enumerate(targets):
            # in this process (the program's own exit codes are tested above, as programs):
            # an interpreter and its imports cost ~2.5 s a send
            out = main_here(
                send_trajectory.main,
                *("--domain-id", domain, "--to", "{:g},{:g}".format(*target)),
                *("--duration", "0.3", "--start-in", "0.1", "--timeout", "30"),
            )
            assert out.returncode == 0, (k, out.stdout + out.stderr, "".join(printed)[-3000:])
            assert "accepted by /inverse_dynamics_controller" in out.stdout
            # the next move (and the end) only once this one has ended on the suite's clock
            # (0.3 s from its start), with its last command answered: not by the wall clock
            start = float(out.stdout.split("starting at t = ")[1].split(" s,")[0])
            wait_for_clock(start + 0.35)
    finally:
        suite.send_signal(signal.SIGINT)
        suite.wait(timeout=60)
        reader.join(10)
    assert suite.returncode == 130, "".join(printed)  # stopped by the Ctrl-C, the bag closed
    run = read_run(bag)
    assert run.followed is not None
    assert run.followed_t is not None
    reached = []
    for target in targets:
        hits = np.flatnonzero(np.all(np.abs(run.followed - target) < 1e-9, axis=1))
        assert hits.size, (target, "".join(printed)[-2000:])
        reached.append(float(run.followed_t[hits[0]]))
    assert reached == sorted(reached)
