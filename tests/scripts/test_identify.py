"""scripts/identify.py against a known truth, through the real suite (issue 36).

The truth is a robot file of this directory (``identification/<arm>_truth.yaml``: deluca
with EI +15 %, ζ ×2, payload −20 %, hub 1 +10 %; single with EI −12 %, ζ ×1.8). The
shipped excitation experiment runs on it through launch.py in lockstep, with the shipped
measurement noise, twice (another seed for the controller's phases and the noise: the
cross-validation bag). identify.py fits from the nominal preset, which is not the truth.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from in_process import launch_here, main_here
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_control.cli import identify
from flexlink_sim.model.params import load_preset

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent / "identification"
#: simulated seconds of each bag (the speed figure of docs/identify.md is for 20 s)
SECONDS = 5.0

#: per arm: the free parameters, and the tolerance on each against the truth (issue 36)
CASES = {
    "deluca": {
        "link_flexural_rigidity": 0.02,
        "modal_damping_ratio": 0.10,
        "payload_mass": 0.02,
        "hub_inertia[0]": 0.03,
    },
    "single": {"link_flexural_rigidity": 0.02, "modal_damping_ratio": 0.10},
}


def truth_values(arm: str) -> dict[str, list[float]]:
    p = load_preset(HERE / f"{arm}_truth.yaml")
    return {
        "link_flexural_rigidity": [float(link.flexural_rigidity or 0.0) for link in p.links],
        "modal_damping_ratio": [link.damping_ratio for link in p.links],
        "payload_mass": [p.payload_mass],
        "hub_inertia[0]": [p.hub_inertia[0]],
    }


def excite(tmp_path: Path, capfd, arm: str, seed: int) -> Path:
    """The shipped excitation experiment on the truth arm, ``seed`` for the phases and
    the noise, in lockstep through launch.py; its bag."""
    doc = yaml.safe_load((ROOT / "experiments" / f"{arm}_identification.yaml").read_text())
    doc["experiment"]["preset"] = str(HERE / f"{arm}_truth.yaml")
    doc["experiment"]["controller"]["seed"] = seed
    doc["experiment"]["simulator"]["seed"] = seed
    exp = tmp_path / f"{arm}_{seed}.yaml"
    exp.write_text(yaml.safe_dump(doc))
    bag = tmp_path / f"bag_{arm}_{seed}"
    out = launch_here(
        capfd,
        *(str(exp), "--lockstep", "--form", "host", "--duration", f"{SECONDS:g}", "--bag", str(bag)),
        *("--domain-id", str(fresh_domain_id())),
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "left the small-deflection" not in out.stdout + out.stderr  # the excitation is sized for it
    return bag


@pytest.mark.ros  # the host runs in this process (in_process.py)
@pytest.mark.host_in_process
@pytest.mark.parametrize("arm", list(CASES))
def test_an_arm_is_identified_from_its_bags_and_predicts_another(tmp_path, capfd, arm):
    bags = [excite(tmp_path, capfd, arm, seed) for seed in (1, 2)]
    out_dir = tmp_path / "identified"
    free = list(CASES[arm])
    full = arm == "deluca"  # the figures, a run on the fitted file and the refusals: once is enough
    said = main_here(
        identify.main,
        *(str(bags[0]), "--start", arm, "--free", *free, "--validate", str(bags[1]), "--out", str(out_dir)),
        *(() if full else ("--no-figures",)),
    )
    assert said.returncode == 0, said.stdout + said.stderr
    summary = json.loads((out_dir / "identification.json").read_text())
    truth, start = truth_values(arm), load_preset(arm)
    for row in summary["estimates"]:
        name = row["name"]
        key = name if name in truth else name.rsplit("[", 1)[0]
        entry = int(name.rsplit("[", 1)[1][:-1]) if key != name else 0
        want = truth[key][entry]
        assert row["start"] != pytest.approx(want, rel=0.01), f"{name}: the start must not be the truth"
        assert abs(row["value"] - want) <= CASES[arm][key] * want, row
        assert abs(row["value"] - want) <= 3.0 * row["standard_error"], row
    assert {r["name"].split("[")[0] for r in summary["estimates"]} >= {k.split("[")[0] for k in free}
    # cross-validation: the fitted arm explains the other bag down to its noise; the start does not
    (validation,) = summary["validation"]
    fitted = np.array(validation["rms_fitted"]) / np.array(validation["noise_floor"])
    nominal = np.array(validation["rms_start"]) / np.array(validation["noise_floor"])
    assert np.all(fitted <= 1.5), fitted
    assert np.max(nominal) >= 5.0, nominal
    # the fitted robot file is the fitted arm, and the suite runs on it
    robot = out_dir / f"{arm}_fitted.yaml"
    fitted_arm = load_preset(robot)
    assert fitted_arm.name == f"{arm}_fitted"
    assert fitted_arm.links[0].length == start.links[0].length
    if not full:
        assert not (out_dir / "fit.png").exists()
        return
    doc = yaml.safe_load((ROOT / "experiments" / f"{arm}_identification.yaml").read_text())
    doc["experiment"]["preset"] = str(robot)
    exp = tmp_path / "on_fitted.yaml"
    exp.write_text(yaml.safe_dump(doc))
    ran = launch_here(capfd, str(exp), "--lockstep", "--form", "host", "--duration", "0.05")
    assert ran.returncode == 0, ran.stdout + ran.stderr
    for kind in ("identification.md", "fit.png", "validation1.png"):
        assert (out_dir / kind).is_file(), kind
    # the refusals a bag can show, one line each
    refused = main_here(identify.main, str(bags[0]), "--free", "link_length", "--out", str(tmp_path / "x"))
    assert refused.returncode == 2
    assert refused.stderr.strip() == (
        "identify: link_length: not a parameter the fit can free "
        "(free: link_flexural_rigidity, modal_damping_ratio, hub_inertia, payload_mass)"
    )
    short = main_here(identify.main, str(bags[0]), "--free", *free, "--max-evaluations", "1")
    assert short.returncode == 1
    assert short.stderr.startswith("identify: the fit did not converge in 1 evaluations"), short.stderr
    assert "link_flexural_rigidity ×" in short.stderr
    assert short.stderr.count("\n") == 1


def test_a_bag_without_joint_states_or_no_bag_is_one_line_and_exit_2(tmp_path):
    ts = get_typestore(Stores.ROS2_KILTED)
    writer = Writer(tmp_path / "clock_only", version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=ts)
    clock = ts.types["rosgraph_msgs/msg/Clock"](
        clock=ts.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
    )
    writer.write(conn, 0, bytes(ts.serialize_cdr(clock, "rosgraph_msgs/msg/Clock")))
    writer.close()
    out = main_here(
        identify.main, str(tmp_path / "clock_only"), "--start", "deluca", "--free", "payload_mass"
    )
    assert out.returncode == 2
    assert out.stderr == (
        f"identify: {tmp_path / 'clock_only'}: missing topic(s) joint_states (present: /clock)\n"
    )
    out = main_here(identify.main, str(tmp_path / "none"), "--free", "payload_mass")
    assert (out.returncode, out.stderr) == (2, f"identify: {tmp_path / 'none'}: not a rosbag2 directory\n")
