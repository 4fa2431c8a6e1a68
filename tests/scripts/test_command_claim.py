"""Only the claimed controller commands the arm, through real processes: an
intruder that answers every state with its own torque on both command topics is refused,
reported by name, and changes nothing (lockstep: the trajectory is the same to the bit);
the claim of an outside controller named at launch; a bad name refused before start."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_harness import fresh_domain_id

from flexlink_msgs_py.bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ("-m", "flexlink_control.cli.launch")
INTRUDER = Path(__file__).resolve().parent / "intruder.py"
OUTSIDE = ROOT / "examples" / "outside_controller.py"
EXPERIMENT = ROOT / "experiments" / "deluca_energy.yaml"


def env_for(domain: int) -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }


def run(
    tmp_path: Path,
    name: str,
    lockstep: bool,
    duration: float,
    beside: list[list[str]],
    *extra: str,
    experiment: Path = EXPERIMENT,
):
    """launch.py with ``beside`` (scripts and their arguments) running in the same domain;
    the bag, and what launch printed followed by what the scripts beside it wrote to stderr."""
    domain = fresh_domain_id()
    mode = ["--lockstep"] if lockstep else []
    others = [
        subprocess.Popen(
            [sys.executable, *script, *mode], env=env_for(domain), stderr=subprocess.PIPE, text=True
        )
        for script in beside
    ]
    bag = tmp_path / name
    try:
        out = subprocess.run(
            [
                *(sys.executable, *LAUNCH, str(experiment), *mode, *extra),
                *("--duration", str(duration), "--bag", str(bag), "--domain-id", str(domain)),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            check=False,
        )
        assert out.returncode == 0, out.stdout + out.stderr
        for p in others:  # still up, or ended by itself (the outside recipe, once the simulator went)
            assert p.poll() in (None, 0), p.stderr.read() if p.stderr else ""
    finally:  # every one is stopped, whatever happened (a CI run left an intruder running)
        for p in others:
            p.send_signal(signal.SIGINT)
        hung = []
        for p in others:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                hung.append(" ".join(map(str, p.args)))
                p.kill()
                p.wait()
    assert not hung, f"not stopped by SIGINT within 30 s: {hung}"
    beside_err = "".join(p.stderr.read() for p in others if p.stderr is not None)
    return read_run(bag, measurements=True), out.stdout + out.stderr + beside_err


def simulator_totals(run) -> dict[str, str]:
    return [d for d in run.diagnostics if d.name == "/simulator"][-1].values


def test_an_intruder_is_refused_reported_and_changes_nothing_in_lockstep(tmp_path):
    # The intruder answers the states it gets, twice each (two topics), from the moment DDS
    # discovery matched it (~0-3 s after the host started), for 0.4 s of them and none
    # stamped after 4 s. Each of its answers must reach the simulator before the run ends,
    # on a reliable keep-all reader, and be refused and counted (800 of 802 in two CI runs:
    # the simulator dropped a held command uncounted, tests/flexlink_sim/node/
    # test_command_inputs.py). A datagram UDP drops is sent again on the writer's next
    # heartbeat (Fast DDS's default period: 3 s), so the host is paced (--lockstep-speed 1,
    # at most real time) and the run goes on for >= 4 s of simulated, so of wall, time past
    # the last answer. The clean run needs no pace: pacing changes no step.
    duration, fights_for, until = 8.0, 0.4, 4.0  # [s] simulated
    heartbeat_s = 3.0
    form = ("--form", "host")
    clean, _ = run(tmp_path, "clean", True, duration, [], *form)
    fought, printed = run(
        tmp_path,
        "fought",
        True,
        duration,
        [
            [
                *(str(INTRUDER), "--answer-for", str(fights_for), "--until", str(until)),
                *("--subscribers", "2"),  # the simulator's reader, the recorder's
            ]
        ],
        *form,
        *("--lockstep-speed", "1"),
    )
    # the arm did exactly what the controller alone made it do
    np.testing.assert_array_equal(fought.true_state.position, clean.true_state.position)
    np.testing.assert_array_equal(fought.true_state.velocity, clean.true_state.velocity)
    totals = simulator_totals(fought)
    assert totals["command_claim"] == "/energy_controller"
    refused = int(totals["refused_commands"])
    found = re.search(r"intruder: answered (\d+) states, stamped ([\d.]+) to ([\d.]+) s", printed)
    assert found, printed
    answered, last = int(found.group(1)), float(found.group(3))
    assert answered >= 1, printed
    assert last <= until <= duration - heartbeat_s - 1.0, printed
    assert refused == 2 * answered, (answered, totals, printed[-2000:])
    assert totals["refused_by_node"] == f"/intruder {refused}"
    assert simulator_totals(clean)["refused_commands"] == "0"
    warnings = [d for d in fought.diagnostics if d.name == "/simulator" and d.level == 1]
    assert any(
        d.message.startswith("refused commands on ")
        and " from /intruder: " in d.message
        and "commanded by /energy_controller (the active controller of the hand-over)" in d.message
        for d in warnings
    ), [d.message for d in warnings]
    # the final line names them too: the count at the simulator's last step (answers still
    # in flight then are counted after it, in its last status above, however fast the run)
    final = re.search(r"refused commands (\d+) \(/intruder (\d+)\)", printed)
    assert final, printed
    assert final.group(1) == final.group(2), printed
    assert 1 <= int(final.group(1)) <= refused
    # the recorder saw both publishers; the report says so
    assert sorted(c.node for c in fought.commanders()) == ["/energy_controller", "/intruder"]


@pytest.mark.realtime
def test_an_intruder_is_refused_in_real_time_while_the_controller_keeps_control(tmp_path):
    fought, _ = run(tmp_path, "fought", False, 6.0, [[str(INTRUDER)]])
    totals = simulator_totals(fought)
    assert totals["command_claim"] == "/energy_controller"
    assert int(totals["refused_commands"]) > 500
    assert totals["refused_by_node"].startswith("/intruder ")
    # its 3 N·m never reached the arm: every applied torque (joint_states' effort) is the
    # controller's; the recorded joint_command mixes both publishers
    assert fought.joint_states is not None
    applied = fought.joint_states.effort
    assert applied is not None
    assert not np.any(np.all(np.isclose(applied, [3.0, -3.0]), axis=1))


def test_an_outside_controller_named_at_launch_holds_the_claim(tmp_path):
    named, _ = run(
        tmp_path,
        "named",
        True,
        1.0,
        [[str(OUTSIDE)], [str(INTRUDER)]],
        "--controller",
        "external",
        "--external-node",
        "/outside_pd",
    )
    totals = simulator_totals(named)
    assert totals["command_claim"] == "/outside_pd"
    assert totals["refused_by_node"].startswith("/intruder ")
    assert named.command_t.size >= 1001


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--controller", "external", "--external-node", "outside_pd"], "must be fully qualified"),
        (["--external-node", "/outside_pd"], "--external-node goes with --controller external"),
    ],
)
def test_bad_claims_are_refused_before_anything_starts(extra, says):
    out = subprocess.run(
        [sys.executable, *LAUNCH, str(EXPERIMENT), "--lockstep", *extra],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 2
    assert says in out.stderr
