"""A controller of the user's own, outside the suite: a plain rclpy node with
standard messages only (examples/outside_controller.py), in its own process, drives the
simulator that ``launch.py --controller external`` starts, in lockstep and real time."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_harness import fresh_domain_id

from flexlink_control.studies.report import commanded_by, compute_metrics, describe
from flexlink_msgs_py.bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ("-m", "flexlink_control.cli.launch")
OUTSIDE = ROOT / "examples" / "outside_controller.py"
EXPERIMENT = ROOT / "experiments" / "deluca_energy.yaml"
KP, KD, SETPOINT = np.array([1.9, 0.3]), np.array([1.5, 0.08]), np.array([0.2, 0.3])


def run_suite(tmp_path: Path, lockstep: bool, duration: float) -> Path:
    """The suite with --controller external, and the recipe beside it in the domain it is
    given by --domain-id; the recipe exits by itself, status 0, once the simulator has gone."""
    domain = fresh_domain_id()
    env = {
        **os.environ,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }
    env.pop("ROS_DOMAIN_ID", None)  # the recipe's own --domain-id puts it in the suite's domain
    bag = tmp_path / "bag"
    mode = ["--lockstep"] if lockstep else []
    outside = subprocess.Popen(
        [sys.executable, str(OUTSIDE), *mode, "--domain-id", str(domain)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        suite = subprocess.run(
            [
                *(sys.executable, *LAUNCH, str(EXPERIMENT), "--controller", "external", *mode),
                *("--duration", str(duration), "--bag", str(bag), "--domain-id", str(domain)),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            check=False,
        )
        assert suite.returncode == 0, suite.stdout + suite.stderr
        try:
            rc = outside.wait(timeout=30)
        except subprocess.TimeoutExpired:
            rc = None
        said = outside.stderr.read() if outside.stderr else ""
        assert rc == 0, f"the recipe did not end by itself with 0 ({rc}): {said}"
        assert "the simulator has gone: the run is over" in said
    finally:
        if outside.poll() is None:
            outside.kill()
            outside.wait()
    return bag


def test_an_outside_node_answers_every_lockstep_step_with_its_own_law(tmp_path):
    run = read_run(run_suite(tmp_path, lockstep=True, duration=1.0), measurements=True)
    assert run.experiment["controller"] == {"name": "external"}  # the bag says who commanded
    assert run.command.shape == (1001, 2)  # every step answered once, the last one too
    # the recorder names the node behind the commands; an outside node announces no plugin
    [only] = run.commanders()
    assert (only.node, only.controller, only.commands) == ("/outside_pd", "", 1001)
    assert (only.t_from, only.t_to) == pytest.approx((0.0, 1.0))
    assert commanded_by(compute_metrics(describe(run))) == "/outside_pd"
    measured = run.joint_states
    assert measured is not None
    expected = KP * (SETPOINT - measured.position) - KD * measured.velocity
    np.testing.assert_allclose(run.command, expected, rtol=0, atol=1e-12)
    assert np.all(np.abs(run.true_state.position[-1, :2] - SETPOINT) < SETPOINT)  # on its way
    # it said what it followed (its own set-point), for every state: the report reads that
    assert run.followed_t is not None
    np.testing.assert_array_equal(run.followed_t, run.true_state.t)
    np.testing.assert_array_equal(describe(run).reference(), np.tile(SETPOINT, (1001, 1)))


@pytest.mark.realtime
def test_an_outside_node_drives_the_arm_in_real_time(tmp_path):
    """8 s: in real time nothing waits for discovery (up to ~3 s here), so the recorder
    and the outside node join while the arm already runs."""
    run = read_run(run_suite(tmp_path, lockstep=False, duration=8.0))
    assert run.experiment["controller"] == {"name": "external"}
    assert run.command.shape[0] > 2000  # of 8001 steps
    assert [c.node for c in run.commanders()] == ["/outside_pd"]
    assert run.command_t[-1] - run.command_t[0] > 2.0


@pytest.mark.parametrize("extra", [["--standby", "energy"]])
def test_external_refuses_what_it_cannot_take_part_in(extra):
    out = subprocess.run(
        [sys.executable, *LAUNCH, str(EXPERIMENT), "--controller", "external", "--lockstep", *extra],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 2
    assert "an external controller cannot be run with standby controllers" in out.stderr
