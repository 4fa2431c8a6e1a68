"""The real-time host (flexlink_control.suite.host): the same suite as the processes form,
to the bit in lockstep, and what held under faults holds in it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from script_module import run_script
from test_launch import bag_data
from test_plugins import launch  # launch.py in a fresh domain, with an environment

from flexlink_control.suite.host import request_fifo
from flexlink_msgs_py.bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]

#: a plugin whose law gives up from t = 50 ms on (what command_torque must turn into zero torque)
FAILING_LAW = """
from dataclasses import dataclass

import numpy as np

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput
from flexlink_msgs_py.errors import FlexlinkError


@dataclass(frozen=True)
class Gains:
    kp: np.ndarray = gain(1.0, "N m/rad", "K_p")


class GivesUp:
    inputs = frozenset({"joints"})

    def __init__(self, gains):
        self.gains = gains

    def reset(self):
        pass

    def compute(self, sample, reference):
        if sample.t >= 0.05:
            raise FlexlinkError("the test law gave up")
        return ControlOutput(self.gains.kp * (reference.theta - sample.theta))


PLUGIN = ControllerPlugin(name="gives_up", law=GivesUp, gains_type=Gains)
"""


@pytest.mark.parametrize("experiment", ["deluca_force_disturbed", "deluca_lqr_kf_disturbed"])
def test_lockstep_bags_of_the_host_equal_the_processes_form(tmp_path, experiment):
    """Every topic but /diagnostics, message by message: the contact and the force law, a
    baseline law on Kalman estimates with a disturbance estimate (the seed's §5.2.5.1 and
    §5.3.4.1 with the estimator: tests/scripts/test_launch.py; all 24: scripts/check_forms.py)."""
    exp = ROOT / "experiments" / f"{experiment}.yaml"
    bags = {form: tmp_path / form for form in ("host", "processes")}
    for form, bag in bags.items():
        out = launch(str(exp), "--lockstep", "--duration", "0.3", "--bag", str(bag), "--form", form)
        assert out.returncode == 0, out.stdout + out.stderr
    host, processes = bag_data(bags["host"]), bag_data(bags["processes"])
    assert set(host) == set(processes)
    for topic, messages in processes.items():
        assert host[topic] == messages, topic
    assert len(processes["/joint_command"]) == 301
    # in lockstep the host records the bag itself: who commanded is in it, as in the
    # recorder of its own process (a hosted controller's /diagnostics: the failing law below)
    run, separate = read_run(bags["host"]), read_run(bags["processes"])
    assert {"/simulator", "/host"} <= {d.name for d in run.diagnostics}
    assert [(c.node, c.label, c.commands) for c in run.commanders()] == [
        (c.node, c.label, c.commands) for c in separate.commanders()
    ]


@pytest.fixture
def failing_law_env(tmp_path) -> dict[str, str]:
    """The gives_up plugin, installed on the path through its entry point."""
    site = tmp_path / "site"
    dist = site / "gives_up-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: gives-up\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[flexlink.controllers]\ngives_up = gives_up_law:PLUGIN\n")
    (site / "gives_up_law.py").write_text(FAILING_LAW)
    return {**os.environ, "PYTHONPATH": str(site)}


@pytest.mark.parametrize("form", ["host", "processes"])
def test_a_law_that_raises_commands_zero_torque_and_says_why(tmp_path, failing_law_env, form):
    exp = tmp_path / "gives_up.yaml"
    exp.write_text(
        "experiment:\n  name: gives_up\n  preset: deluca\n  duration: 0.1\n  rate_hz: 1000.0\n"
        "  setpoint: [0.2, 0.3]\n  controller:\n    name: gives_up\n"
    )
    bag = tmp_path / "bag"
    out = launch(str(exp), "--lockstep", "--bag", str(bag), "--form", form, env=failing_law_env)
    assert out.returncode == 0, out.stdout + out.stderr
    run = read_run(bag)
    assert run.command.shape == (101, 2)  # every step answered, the failing ones too
    given_up = run.command_t >= 0.05
    assert (run.command[given_up] == 0.0).all()
    assert (run.command[~given_up] != 0.0).any()
    errors = [d.message for d in run.diagnostics if d.name == "/gives_up_controller" and d.level == 2]
    assert errors, [d.message for d in run.diagnostics]
    assert all(m == "control law failed, commanding zero torque: the test law gave up" for m in errors)


@pytest.mark.realtime
def test_the_host_reports_its_ticks_on_diagnostics_and_in_the_summary(tmp_path):
    """Real time, 1 kHz for 1.5 s: the host's status every second (ticks, overruns, the tick
    work's percentiles, where the time goes) and its line at the end."""
    bag = tmp_path / "bag"
    exp = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"
    out = launch(str(exp), "--duration", "1.5", "--bag", str(bag))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "in the real-time host (one process, one loop)" in out.stdout
    (line,) = [x for x in out.stdout.splitlines() if x.startswith("launch: host: ")]
    assert " ticks, " in line
    assert " overruns (" in line
    run = read_run(bag)
    # step 0 waited for the recorder's readers of every topic, the hosted nodes' too
    assert run.sim_time_from_clock
    assert run.true_state.t[0] == 0.0
    assert run.state_estimate is not None
    assert run.state_estimate.t[0] == 0.0
    assert run.command_t[0] == 0.0
    host = [d for d in run.diagnostics if d.name == "/host"]
    assert host, "no status of the host on /diagnostics"
    values = host[-1].values
    assert values["form"] == "host"
    assert values["mode"] == "realtime"
    assert int(values["ticks"]) > 0
    for stage in ("simulator", "filter", "law", "command", "publish"):
        assert f"{stage}_mean_us" in values, stage
    assert float(values["work_p50_us"]) <= float(values["work_p99_us"])


def test_scheduling_asks_and_falls_back_with_one_line():
    assert request_fifo(0) is None
    refused = request_fifo(1000)  # no such priority: refused by the OS as an unprivileged user is
    assert refused is not None
    assert refused.startswith("host: SCHED_FIFO 1000 refused (")
    assert "\n" not in refused
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # nothing changed


@pytest.mark.realtime
@pytest.mark.machine  # its two busy loops starved a parallel worker's tests into their timeouts
def test_deluca_energy_stays_stable_on_a_loaded_machine_and_says_it_was_overloaded(tmp_path):
    """Real time for 20 s with both cores taken by two busy loops (the run that spun joint 2
    to 390 rad as processes): the host still answers each step before the next, so the arm
    follows what it does in lockstep, and the run is reported as overloaded."""
    exp = ROOT / "experiments" / "deluca_energy.yaml"
    reference, loaded = tmp_path / "lockstep", tmp_path / "loaded"
    out = launch(str(exp), "--lockstep", "--duration", "20", "--bag", str(reference))
    assert out.returncode == 0, out.stdout + out.stderr
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        out = launch(str(exp), "--duration", "20", "--bag", str(loaded))
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    assert out.returncode == 0, out.stdout + out.stderr
    assert "diverged" not in out.stdout + out.stderr
    runs = {name: read_run(bag) for name, bag in (("lockstep", reference), ("loaded", loaded))}
    setpoint = np.array(runs["lockstep"].experiment["setpoint"])
    final = {}
    for name, run in runs.items():
        theta = run.true_state.position[:, :2]
        assert np.isfinite(theta).all(), name
        final[name] = np.abs(theta[run.true_state.t >= run.true_state.t[-1] - 2.0] - setpoint).max()
    # the loaded run simulates fewer seconds if it fell behind the wall clock; where it got
    # to, its error is the lockstep's (the same discrete loop: each command answers the step before)
    assert final["loaded"] <= max(2.0 * final["lockstep"], 0.05), final
    warnings = [d.message for d in runs["loaded"].diagnostics if d.level == 1]
    assert any("real time" in m for m in warnings), warnings


def test_check_forms_compares_the_two_forms_topic_by_topic():
    out = run_script("check_forms", str(ROOT / "experiments" / "single_energy.yaml"), "--duration", "0.2")
    assert out.returncode == 0, out.stdout + out.stderr
    (line,) = [x for x in out.stdout.splitlines() if x.startswith("single_energy: ")]
    assert line.endswith(": same")
    assert "check_forms: 1 of 1 experiments the same" in out.stdout
    bad = run_script("check_forms", "--duration", "-1")
    assert bad.returncode == 2
    assert "--duration must be > 0" in bad.stderr


def test_lockstep_speed_paces_the_host_and_bad_values_are_usage_errors(tmp_path):
    """--lockstep-speed 2: 1 s simulated takes at least 0.5 s of wall time (a lower bound the
    parameter gives, whatever the machine), every step still answered once."""
    exp = str(ROOT / "experiments" / "deluca_energy.yaml")
    bag = tmp_path / "bag"
    out = launch(exp, "--lockstep", "--duration", "1", "--lockstep-speed", "2", "--bag", str(bag))
    assert out.returncode == 0, out.stdout + out.stderr
    (done,) = [
        x for x in out.stderr.splitlines() + out.stdout.splitlines() if "]: done: 1 s simulated in " in x
    ]
    wall = float(done.split(" simulated in ")[1].split(" s wall")[0])
    assert wall >= 0.5 - 1e-3, done
    run = read_run(bag)
    assert run.command.shape[0] == 1001
    for bad, says in (
        (["--lockstep-speed", "-1", "--lockstep"], "--lockstep-speed must be a finite number > 0"),
        (["--lockstep-speed", "nan", "--lockstep"], "--lockstep-speed must be a finite number > 0"),
        (["--lockstep-speed", "1"], "it goes with --lockstep and --form host"),
        (
            ["--lockstep-speed", "1", "--lockstep", "--form", "processes"],
            "it goes with --lockstep and --form host",
        ),
    ):
        refused = launch(exp, *bad)
        assert refused.returncode == 2, refused.stderr
        assert says in refused.stderr
