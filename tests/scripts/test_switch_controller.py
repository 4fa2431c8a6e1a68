"""scripts/switch_controller.py against a running multi-process suite, in both timing modes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from flexlink_control.interface import Reference, Sample
from flexlink_control.inverse_dynamics import InverseDynamicsController, InverseDynamicsGains
from flexlink_control.sliding_mode import SlidingModeController, SlidingModeGains
from flexlink_msgs_py import convert
from flexlink_sim.model import build_model
from flexlink_sim.params import load_preset

ROOT = Path(__file__).resolve().parents[2]
LAUNCH, SWITCH = ROOT / "scripts" / "launch.py", ROOT / "scripts" / "switch_controller.py"
TYPESTORE = get_typestore(Stores.ROS2_KILTED)
SETPOINT = [1.0, 1.4]
EXPERIMENT = """
experiment:
  name: switch_test
  preset: book
  duration: {duration}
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


def run_with_switch(
    tmp_path: Path, lockstep: bool, duration: float, in_process: bool = False
) -> tuple[dict, str]:
    exp = tmp_path / "switch.yaml"
    exp.write_text(EXPERIMENT.format(duration=duration))
    bag, domain = tmp_path / "bag", str(fresh_domain_id())
    args = [str(exp), "--bag", str(bag), "--domain-id", domain] + (["--lockstep"] if lockstep else [])
    args += ["--in-process"] if in_process else []
    suite = subprocess.Popen(
        [sys.executable, str(LAUNCH), *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        # no fixed wait: the script waits for the controllers' services itself
        switched = subprocess.run(
            [sys.executable, str(SWITCH), "--to", "sliding_mode", "--domain-id", domain, "--timeout", "30"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        out, _ = suite.communicate(timeout=120)
    finally:
        if suite.poll() is None:
            suite.kill()
            suite.wait()
    assert switched.returncode == 0, switched.stdout + switched.stderr
    assert suite.returncode == 0, out
    return read_bag(bag), switched.stdout


def handoff(data: dict) -> int:
    """The stamp the inverse-dynamics controller stopped after, from its latched status."""
    statuses = [convert.read_controller_status(m) for _, m in data["/controller_handoff"]]
    stopped = [s for s in statuses if s.name == "/inverse_dynamics_controller" and not s.active]
    assert len(stopped) == 1, statuses
    return stopped[0].last_answered_ns


def sim_counters(data: dict) -> dict[str, str]:
    last = [s for _, a in data["/diagnostics"] for s in a.status if s.name == "/simulator"][-1]
    return {kv.key: kv.value for kv in last.values}


@pytest.mark.parametrize("in_process", [False, True], ids=["processes", "in-process"])
def test_lockstep_switch_answers_every_step_once_with_the_right_law(tmp_path, in_process):
    duration = 8.0 if in_process else 4.0  # in one process the run is faster: keep the switch mid-run
    data, printed = run_with_switch(tmp_path, lockstep=True, duration=duration, in_process=in_process)
    assert "inverse_dynamics → sliding_mode" in printed
    states, cmds = data["/sim/true_state"], data["/effort_controller/commands"]
    assert len(states) == len(cmds) == round(duration * 1000) + 1
    assert sim_counters(data)["unexpected_commands"] == "0"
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
        np.testing.assert_allclose(cmd.data, expected, rtol=1e-12, atol=1e-15)


def test_realtime_switch_keeps_the_commands_flowing(tmp_path):
    """1 kHz real time, three processes and the recorder: the simulator holds the last
    command during the switch; the watchdog (50 ms) must not trip."""
    data, printed = run_with_switch(tmp_path, lockstep=False, duration=8.0)
    assert "inverse_dynamics → sliding_mode" in printed
    assert sim_counters(data)["watchdog_trips"] == "0"
    handoff(data)
    # the recorder's receive times [ns] of the commands around the switch
    times = np.array([t for t, _ in data["/effort_controller/commands"]])
    switch_at = next(t for t, m in data["/controller_handoff"] if m.message == "inactive")
    near = times[np.abs(times - switch_at) < 0.5e9]
    gaps = np.diff(near) * 1e-6
    assert gaps.max() < 50.0, gaps.max()  # ms; well inside the watchdog


def test_switching_to_a_controller_that_is_not_loaded_is_a_clear_error():
    out = subprocess.run(
        [
            sys.executable,
            str(SWITCH),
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


@pytest.mark.parametrize("bad", [["--to", "pid"], ["--to", "energy", "--domain-id", "300"]])
def test_bad_arguments_are_usage_errors(bad):
    out = subprocess.run([sys.executable, str(SWITCH), *bad], capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert "error" in out.stderr
