"""scripts/switch_controller.py against a running multi-process suite, in both timing modes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from flexlink_control.laws.inverse_dynamics import InverseDynamicsController, InverseDynamicsGains
from flexlink_control.laws.protocol import Reference, Sample
from flexlink_control.laws.sliding_mode import SlidingModeController, SlidingModeGains
from flexlink_control.studies.report import commanded_by, compute_metrics, describe
from flexlink_control.suite.registry import NODES
from flexlink_msgs_py.bag.reader import read_run
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.runtime import proc_stats, progress
from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.params import load_preset

ROOT = Path(__file__).resolve().parents[2]
SIMULATOR_MODULE = NODES["simulator"].module
LAUNCH, SWITCH = ("-m", "flexlink_control.cli.launch"), ("-m", "flexlink_control.cli.switch")
TYPESTORE = get_typestore(Stores.ROS2_KILTED)
SETPOINT = [1.0, 1.4]
EXPERIMENT = """
experiment:
  name: switch_test
  preset: book
  duration: {duration}
  rate_hz: {rate_hz}
  setpoint: [1.0, 1.4]
  controller: {{name: inverse_dynamics, kp: [10.5, 15.5], kd: [10.9, 15.0]}}
  standby:
    - {{name: sliding_mode, lam: [2.0, 2.0], eta: [1.0, 1.0], delta_f: [0.0, 0.0], boundary: tanh, phi: 0.05}}
"""


def read_bag(path: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            out[conn.topic] = [
                (t, TYPESTORE.deserialize_cdr(d, conn.msgtype))
                for _, t, d in reader.messages(connections=[conn])
            ]
    return out


def child_pid(parent: int, module: str) -> int:
    """The PID of ``parent``'s child process running ``python -m module`` (exec'd, or forked
    with that command line as its title)."""
    for pid in proc_stats.children(parent):
        argv = proc_stats.command_line(pid)
        if argv is not None and module in argv:
            return pid
    raise AssertionError(f"no child of {parent} runs {module}")


def run_with_switch(
    tmp_path: Path,
    lockstep: bool,
    duration: float,
    in_process: bool = False,
    rate_hz: float = 1000.0,
    experiment: str = EXPERIMENT,
    to: str = "sliding_mode",
    extra: tuple[str, ...] = (),
    switch_exit: int = 0,
) -> tuple[dict, str]:
    """Launch the suite (``extra``: more of launch.py's options), switch once it is
    stepping (the simulator has logged progress), and return the bag and what the script
    printed; its exit status must be ``switch_exit``."""
    exp = tmp_path / "switch.yaml"
    exp.write_text(experiment.format(duration=duration, rate_hz=rate_hz))
    bag, domain = tmp_path / "bag", str(fresh_domain_id())
    args = [str(exp), "--bag", str(bag), "--domain-id", domain, "--progress-json"]
    args += ["--lockstep"] if lockstep else []
    args += ["--lockstep-speed", "1"] if lockstep and in_process else []
    args += ["--form", "host" if in_process else "processes", *extra]
    suite = subprocess.Popen(
        [sys.executable, *LAUNCH, *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(suite.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        # the suite is stepping: a progress line past t = 0 (at t = 0 the controller may still
        # be waiting for its command subscribers, and would hand over having answered nothing)
        while not any(
            r["sim_time_s"] > 0.05 for r in progress.parse_lines("".join(lines), progress.PROGRESS)
        ):
            assert time.monotonic() < deadline, "".join(lines)
            assert suite.poll() is None, "".join(lines)
            time.sleep(0.05)
        # lockstep in processes: the simulator waits, stopped, while switch_controller.py
        # starts and discovers the suite (1.5-4.5 s here), so the switch is mid-run however
        # fast the steps go (a CI run's 6 s of steps ended before it: nothing handed over)
        paused = child_pid(suite.pid, SIMULATOR_MODULE) if lockstep and not in_process else None
        if paused is not None:
            os.kill(paused, signal.SIGSTOP)
        try:
            switched = subprocess.run(
                [sys.executable, *SWITCH, "--to", to, "--domain-id", domain, "--timeout", "30"],
                capture_output=True,
                text=True,
                timeout=60,
                check=False,
            )
        finally:
            if paused is not None:
                os.kill(paused, signal.SIGCONT)
        suite.wait(timeout=120)
        reader.join(timeout=10)
    finally:
        if suite.poll() is None:
            suite.kill()
            suite.wait()
    out = "".join(lines)
    (tmp_path / "launch.log").write_text(
        out + switched.stdout + switched.stderr
    )  # for a failure's post-mortem
    assert switched.returncode == switch_exit, switched.stdout + switched.stderr
    assert suite.returncode == 0, out
    return read_bag(bag), switched.stdout + switched.stderr


def handoff(data: dict) -> int:
    """The stamp the inverse-dynamics controller stopped after, from its latched status."""
    statuses = [convert.read_controller_status(m) for _, m in data["/controller_handoff"]]
    stopped = [  # its "inactive" of the switch (not the one it announced itself with when configured)
        s
        for s in statuses
        if s.name == "/inverse_dynamics_controller" and not s.active and s.last_answered_ns >= 0
    ]
    assert len(stopped) == 1, statuses
    return stopped[0].last_answered_ns


def watchdog_trips_at(data: dict) -> list[float]:
    """The simulation times [s] at which the simulator said its watchdog tripped."""
    return [
        float({kv.key: kv.value for kv in s.values}["sim_time_s"])
        for _, a in data["/diagnostics"]
        for s in a.status
        if s.name == "/simulator" and s.message.startswith("watchdog: no command")
    ]


def sim_counters(data: dict) -> dict[str, str]:
    last = [s for _, a in data["/diagnostics"] for s in a.status if s.name == "/simulator"][-1]
    return {kv.key: kv.value for kv in last.values}


@pytest.mark.parametrize("in_process", [False, True], ids=["processes", "host"])
def test_lockstep_switch_answers_every_step_once_with_the_right_law(tmp_path, in_process):
    # mid-run however fast the steps go: the processes form's simulator is paused while
    # switch_controller.py works; the host is paced to real time (--lockstep-speed 1), so
    # its 10 s take >= 10 s of wall time (unpaced, a CI run's 10 s took 4.85 s and ended first)
    duration = 10.0 if in_process else 6.0
    data, printed = run_with_switch(tmp_path, lockstep=True, duration=duration, in_process=in_process)
    assert "inverse_dynamics → sliding_mode" in printed
    states, cmds = data["/sim/true_state"], data["/joint_command"]
    assert len(states) == len(cmds) == round(duration * 1000) + 1
    counters = sim_counters(data)
    assert counters["unexpected_commands"] == "0"
    # the switch moved the command claim, once, and refused nothing on the way
    assert (counters["command_claim"], counters["claim_moves"]) == ("/sliding_mode_controller", "1")
    assert counters["refused_commands"] == "0"
    stop = handoff(data)
    assert 0 < stop < (duration - 0.1) * 1e9, "the switch happened mid-run"
    model = build_model(load_preset("book"))
    idc = InverseDynamicsController(
        model, InverseDynamicsGains(np.array([10.5, 15.5]), np.array([10.9, 15.0]))
    )
    smc = SlidingModeController(
        model,
        SlidingModeGains(np.ones(2) * 2.0, np.ones(2), np.zeros(2), boundary="tanh", phi=0.05),
    )
    reference = Reference.setpoint(np.array(SETPOINT))
    names = list(states[0][1].name)
    for (_, state), (_, cmd) in zip(states, cmds, strict=True):
        s = convert.read_joint_state(state, names)
        law = idc if s.stamp_ns <= stop else smc
        expected = law.compute(Sample.from_state(s.stamp_ns * 1e-9, s.position, s.velocity, 2), reference).tau
        np.testing.assert_allclose(cmd.effort, expected, rtol=1e-12, atol=1e-15)
    # the report names who commanded each interval, from each command's publisher
    metrics = compute_metrics(describe(read_run(tmp_path / "bag")))
    assert commanded_by(metrics) == "inverse_dynamics → sliding_mode"
    first, second = metrics["commanded_by"]
    assert (first["node"], second["node"]) == ("/inverse_dynamics_controller", "/sliding_mode_controller")
    t0 = states[0][1].header.stamp.sec + states[0][1].header.stamp.nanosec * 1e-9
    assert first["from_s"] == 0.0
    assert first["to_s"] == pytest.approx(stop * 1e-9 - t0, abs=1e-9)  # its last answer
    assert second["from_s"] == pytest.approx(first["to_s"] + 1e-3, abs=1e-9)  # the next step
    assert first["commands"] + second["commands"] == len(cmds)


@pytest.mark.realtime
def test_realtime_switch_hands_the_commands_over(tmp_path):
    """Real time, three processes and the recorder, at 200 Hz (at 1 kHz this 2-core
    machine misses a third of the periods with this many processes, switch or not).
    The switch must hand the commands over and control must go on. How long the
    simulator holds the last command varies with DDS timing (docs/controllers.md): at
    worst the watchdog trips once and recovers when the new controller's commands come.
    (A stall of the simulator's own process trips nothing: the watchdog counts the arm's
    steps, flexlink_sim.simulation.stepping.)"""
    data, printed = run_with_switch(tmp_path, lockstep=False, duration=8.0, rate_hz=200.0)
    assert "inverse_dynamics → sliding_mode" in printed
    # the latest status of each controller (the bag's order across two writers is arrival order)
    latest = {
        s.name: s.active for s in (convert.read_controller_status(m) for _, m in data["/controller_handoff"])
    }
    assert latest == {"/sliding_mode_controller": True, "/inverse_dynamics_controller": False}
    counters = sim_counters(data)
    assert (counters["command_claim"], counters["refused_commands"]) == ("/sliding_mode_controller", "0")
    first = data["/sim/true_state"][0][1].header.stamp
    switch_s = (handoff(data) - first.sec * 10**9 - first.nanosec) * 1e-9
    trips = f"trips at t = {watchdog_trips_at(data)} s, the hand-over after {switch_s:.3f} s"
    assert int(counters["watchdog_trips"]) <= 1, trips
    assert counters["watchdog_tripped"] == "False"  # commands flow again at the end
    times = np.array([t for t, _ in data["/joint_command"]])
    last_second = times[times > times[-1] - 1e9]
    assert len(last_second) > 150  # 200 Hz: the new controller commands every period


def test_a_locked_suite_refuses_the_switch_and_keeps_its_controller(tmp_path):
    """launch.py --locked: the standby refuses to activate, the switch fails with exit 1,
    and the run goes on to its end commanded by the controller it started with."""
    data, printed = run_with_switch(
        tmp_path, lockstep=True, duration=8.0, in_process=True, extra=("--locked",), switch_exit=1
    )
    assert "activate failed" in printed, printed
    refusals = [
        s.message
        for _, a in data["/diagnostics"]
        for s in a.status
        if s.name == "/sliding_mode_controller" and s.message.startswith("refused activate")
    ]
    assert refusals, "the standby said nothing"
    assert "launch.py --locked" in refusals[0]
    counters = sim_counters(data)
    assert (counters["command_claim"], counters["claim_moves"]) == ("/inverse_dynamics_controller", "0")
    states, cmds = data["/sim/true_state"], data["/joint_command"]
    assert len(states) == len(cmds) == 8001  # every step answered, by the one controller
    metrics = compute_metrics(describe(read_run(tmp_path / "bag")))
    assert commanded_by(metrics) == "inverse_dynamics"


def test_switching_to_a_controller_that_is_not_loaded_is_a_clear_error():
    out = subprocess.run(
        [
            sys.executable,
            *SWITCH,
            "--to",
            "force",
            "--domain-id",
            str(fresh_domain_id()),
            "--timeout",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 2
    assert "no controller /force_controller" in out.stderr


@pytest.mark.parametrize(
    ("bad", "says"),
    [
        (["--to", "pid"], "unknown controller 'pid' (registered: energy, "),
        (["--to", "energy", "--domain-id", "300"], "error"),
    ],
)
def test_bad_arguments_are_usage_errors(bad, says):
    out = subprocess.run([sys.executable, *SWITCH, *bad], capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert says in out.stderr


PLUGIN_EXPERIMENT = """
experiment:
  name: plugin_switch
  preset: deluca
  duration: {duration}
  rate_hz: {rate_hz}
  setpoint: [0.2, 0.3]
  controller: {{name: example_pd, kp: [1.9, 0.3], kd: [1.5, 0.08]}}
  standby:
    - {{name: inverse_dynamics, kp: [10.5, 15.5], kd: [10.9, 15.0]}}
"""


def test_a_plugin_controller_swaps_live_with_a_built_in_law_in_lockstep(tmp_path):
    """The example plugin (examples/flexlink_example_pd), hosted by the generic node in
    its own process, hands over to inverse dynamics: every step answered once."""
    data, printed = run_with_switch(
        tmp_path, lockstep=True, duration=6.0, experiment=PLUGIN_EXPERIMENT, to="inverse_dynamics"
    )
    assert "example_pd → inverse_dynamics" in printed
    metrics = compute_metrics(describe(read_run(tmp_path / "bag")))
    assert commanded_by(metrics) == "example_pd → inverse_dynamics"
    assert len(data["/sim/true_state"]) == len(data["/joint_command"]) == 6001
    assert sim_counters(data)["unexpected_commands"] == "0"
    statuses = [convert.read_controller_status(m) for _, m in data["/controller_handoff"]]
    assert any(
        s.name == "/example_pd_controller" and not s.active and s.last_answered_ns > 0 for s in statuses
    )
