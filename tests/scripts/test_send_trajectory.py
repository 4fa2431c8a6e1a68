"""scripts/send_trajectory.py against a real controller node spun in this process."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator

import numpy as np
import pytest
from ros_harness import RosHarness, controller_node

from flexlink_control.reference.trajectory import Trajectory

InverseDynamicsNode = controller_node("inverse_dynamics")

SEND = ("-m", "flexlink_control.cli.send_trajectory")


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
    assert "sent 1 points over 2 s to 1 subscriber(s)" in out.stdout
    harness.spin_until(lambda: isinstance(ctrl.schedule.latest, Trajectory), 10.0, "the trajectory")
    traj = ctrl.schedule.latest
    assert traj.kind == "quintic"
    start = traj.start  # stamp 0: the controller's newest input time (none yet: 0)
    np.testing.assert_allclose(traj.sample(start + 1.0).theta, [0.3, -0.05])  # halfway: the mean
    np.testing.assert_allclose(traj.sample(start + 2.0).theta, [0.5, -0.3])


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
    assert "no controller subscribes /joint_reference" in out.stderr
