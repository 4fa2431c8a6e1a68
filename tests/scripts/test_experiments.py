"""Every shipped experiment loads, wires its nodes consistently, and runs through launch.py."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
from in_process import launch_here
from ros_harness import fresh_domain_id

from flexlink_control.laws import plugins
from flexlink_control.suite import wiring
from flexlink_control.suite.experiment import ExperimentError, load_experiment

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.yaml"))


SEED_LAWS = ("energy", "force", "inverse_dynamics", "sliding_mode")


def test_every_controller_has_an_experiment_on_book_deluca_and_single():
    """The seed's laws on every shipped arm that suits them; the baselines and the learned
    policy on deluca; the identification excitation on deluca and single."""
    used = {(load_experiment(p).controller["name"], load_experiment(p).preset) for p in EXPERIMENTS}
    assert sorted(plugins.builtin()) == sorted([*SEED_LAWS, "joint_pd", "lqr", "policy", "excitation"])
    for name in plugins.builtin():
        assert (name, "deluca") in used, name
    for name in (*SEED_LAWS, "excitation"):
        assert (name, "single") in used, name
    for name in ("inverse_dynamics", "sliding_mode", "energy"):
        assert (name, "book") in used, name


def test_a_three_link_robot_file_ships_with_an_experiment():
    """A robot file that is not a preset, named relative to the experiment file."""
    arms = [
        p
        for p in EXPERIMENTS
        if load_experiment(p).preset == str(ROOT / "experiments" / "robots" / "arm3.yaml")
    ]
    assert [p.stem for p in arms] == ["arm3_energy"]
    assert "preset: robots/arm3.yaml" in arms[0].read_text()


@pytest.mark.ros  # the host runs in this process (in_process.py)
@pytest.mark.host_in_process
@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: p.stem)
def test_shipped_experiment_runs_briefly_through_launch(path, capfd):
    out = launch_here(capfd, str(path), "--lockstep", "--form", "host", "--duration", "0.05")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "done in" in out.stdout


def subscribers(params: dict) -> dict[str, int]:
    return {e.split("=")[0]: int(e.split("=")[1]) for e in params["simulator"]["start_subscribers"]}


def test_standby_controllers_are_counted_in_every_lockstep_wait(tmp_path):
    """SMC on the estimate, inverse dynamics on the estimate too, energy on joint_states
    and strain, with a recorder: every publisher waits for all of them."""
    exp = load_experiment(ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml")
    exp = dataclasses.replace(exp, standby=[*exp.standby, {"name": "energy"}])
    params = wiring.node_parameters(exp, lockstep=True, bag=tmp_path / "bag", storage="mcap")
    assert params["sliding_mode_controller"]["initial_state"] == "active"
    assert params["inverse_dynamics_controller"]["initial_state"] == "inactive"
    assert params["energy_controller"]["initial_state"] == "inactive"
    assert params["estimator"]["lockstep_output_subscribers"] == 2 + 1  # two controllers, the recorder
    counts = subscribers(params)
    assert counts["joint_states"] == 1 + 1 + 1  # recorder, estimator, energy
    assert counts["strain"] == 1 + 1  # recorder, energy
    assert "sim/true_state" in counts
    assert counts["sim/true_state"] == 1
    assert counts["/clock"] == 2 + 3 + 1  # recorder (records it, runs on it), three controllers, estimator
    for node in ("sliding_mode_controller", "inverse_dynamics_controller", "energy_controller"):
        assert params[node]["lockstep_command_subscribers"] == 2
    # the simulator's command reader waits for all three writers, standby ones included
    assert params["simulator"]["lockstep_command_publishers"] == 3


@pytest.mark.parametrize(
    ("lockstep", "hosted", "waits"),
    [(True, False, True), (False, False, True), (False, True, True), (True, True, False)],
    ids=["lockstep-processes", "realtime-processes", "realtime-host", "lockstep-host"],
)
def test_step_0_waits_for_a_recorder_of_its_own_process_to_match_every_publisher(
    tmp_path, lockstep, hosted, waits
):
    """The recorder expects each recorded topic's publishers over the suite (standby
    controllers included); the host's lockstep recorder is a hosted node: nothing to wait for."""
    exp = load_experiment(ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml")
    params = wiring.node_parameters(exp, lockstep, tmp_path / "bag", "mcap", hosted=hosted)
    assert params["simulator"].get("wait_for_recorder", False) is waits
    if not waits:
        assert "ready_publishers" not in params["recorder"]
        return
    expected = dict(e.split("=") for e in params["recorder"]["ready_publishers"])
    assert expected["joint_states"] == expected["sim/true_state"] == expected["/clock"] == "1"
    assert expected["state_estimate"] == "1"
    assert expected["joint_command"] == "2"  # sliding mode, inverse dynamics on standby
    assert expected["controller_handoff"] == "2"
    assert int(expected["/diagnostics"]) == 4  # simulator, estimator, two controllers
    assert "joint_reference" not in expected  # nobody of the suite publishes it


def test_force_experiment_gives_the_surface_to_simulator_and_controller(tmp_path):
    exp = load_experiment(ROOT / "experiments" / "deluca_force.yaml")
    params = wiring.node_parameters(exp, lockstep=False, bag=None, storage="mcap")
    sim, ctrl = params["simulator"], params["force_controller"]
    assert sim["contact_enabled"] is True
    for key in ("contact_point", "contact_normal", "contact_stiffness"):
        assert sim[key] == ctrl[key]
    assert sim["contact_damping"] == 2.0
    assert ctrl["rate_hz"] == sim["rate_hz"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("  standby:\n    - {name: force}\n", "needs a contact surface"),
        ("  standby:\n    - {name: energy}\n    - {name: energy}\n", "loaded once"),
        ("  standby:\n    - {name: pid}\n", "standby[0].name"),
        ("  contact: {point: [1, 0], normal: [1, 0], stifness: 10}\n", "experiment.contact.stifness"),
    ],
)
def test_bad_standby_and_contact_sections_are_clear_errors(tmp_path, change, message):
    text = (ROOT / "experiments" / "seed_5_2_5_1_inverse_dynamics.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.rstrip("\n") + "\n" + change)
    with pytest.raises(ExperimentError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_experiment(bad)


def test_a_robot_file_path_is_taken_relative_to_the_experiment_and_checked(tmp_path, monkeypatch):
    seed = (ROOT / "experiments" / "seed_5_2_5_1_inverse_dynamics.yaml").read_text()
    robot = tmp_path / "robots" / "arm.yaml"
    robot.parent.mkdir()
    robot.write_text((ROOT / "src" / "flexlink_sim" / "flexlink_sim" / "presets" / "book.yaml").read_text())
    exp = tmp_path / "exp" / "e.yaml"
    exp.parent.mkdir()
    monkeypatch.chdir(ROOT)  # not the experiment's folder
    for given in ("../robots/arm.yaml", str(robot), "../robots/../robots/arm.yaml"):
        exp.write_text(seed.replace("preset: book", f"preset: {given}"))
        assert load_experiment(exp).preset == str(robot.resolve())
    exp.write_text(seed.replace("preset: book", "preset: book"))
    assert load_experiment(exp).preset == "book"  # a shipped name stays a name
    robot.write_text("robot: [not, a, mapping")
    exp.write_text(seed.replace("preset: book", "preset: ../robots/arm.yaml"))
    with pytest.raises(ExperimentError, match=r"experiment\.preset: .*not valid YAML"):
        load_experiment(exp)


@pytest.mark.parametrize(
    ("stem", "joints"), [("single_energy", "joint 1"), ("arm3_energy", "joint 1, joint 2, joint 3")]
)
def test_the_report_of_a_run_is_right_for_its_number_of_links(tmp_path, stem, joints):
    """Through the real command lines: a 0.3 s lockstep run, then report.py on its bag
    (the report once said "per joint (joint 1, joint 2)" of a 3-link run)."""
    bag, out = tmp_path / "bag", tmp_path / "report"
    run = subprocess.run(
        [
            *(
                sys.executable,
                *("-m", "flexlink_control.cli.launch"),
                str(ROOT / "experiments" / f"{stem}.yaml"),
            ),
            *("--lockstep", "--form", "host", "--duration", "0.3", "--bag", str(bag)),
            *("--domain-id", str(fresh_domain_id())),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    report = subprocess.run(
        [sys.executable, "-m", "flexlink_control.cli.report", str(bag), "--out", str(out), "--no-animation"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert report.returncode == 0, report.stderr
    index = (out / "index.md").read_text()
    assert f"per joint ({joints}) against" in index
    assert "| 0–0.3 |" in index  # "last 5 s" of a 0.3 s run is the whole run, and says so
    (m,) = json.loads((out / "metrics.json").read_text())["runs"]
    n = joints.count("joint")
    assert len(m["joints"]["final_error_rad"]) == n
    assert len(m["torque"]["peak_Nm"]) == n
    for name in ("joints.png", "modes.png", "torques.png"):
        assert (out / stem / name).stat().st_size > 1000
