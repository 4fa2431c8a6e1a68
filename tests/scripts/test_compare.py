"""scripts/compare.py: the study runs experiments through the suite and writes one report."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import yaml
from ros_harness import fresh_domain_id
from script_module import load_script, run_script

ROOT = Path(__file__).resolve().parents[2]
compare = load_script("compare")


def run_compare(*args: str) -> subprocess.CompletedProcess[str]:
    return run_script("compare", *args, timeout=400, domain_id=fresh_domain_id())


def test_the_study_is_the_seeds_book_runs_and_six_controllers_on_disturbed_deluca():
    seen = {}
    for name in compare.STUDY:
        exp = yaml.safe_load((ROOT / "experiments" / f"{name}.yaml").read_text())["experiment"]
        seen[name] = exp
    book = {n for n, e in seen.items() if e["preset"] == "book"}
    assert {"seed_5_2_5_1_inverse_dynamics", "seed_5_2_5_2_energy", "seed_5_3_4_2_sliding_mode"} <= book
    assert any(n.startswith("seed_5_3_4_1") for n in book)
    deluca = {e["controller"]["name"]: e for e in seen.values() if e["preset"] == "deluca"}
    assert set(deluca) == {"inverse_dynamics", "energy", "sliding_mode", "force", "joint_pd", "lqr"}
    for e in deluca.values():  # the same disturbance on every deluca run
        assert e["simulator"]["disturbance_amplitude"] == [0.01, 0.01], e["name"]


def test_compare_runs_each_experiment_and_writes_one_report(tmp_path):
    out = run_compare(
        str(ROOT / "experiments" / "deluca_energy_disturbed.yaml"),
        str(ROOT / "experiments" / "seed_5_3_4_1_inverse_dynamics_kf.yaml"),
        "--duration",
        "0.2",
        "--no-animation",
        "--out",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "[1/2] deluca_energy_disturbed: 0.2 s simulated" in out.stdout
    assert "[2/2] seed_5_3_4_1_inverse_dynamics_kf: 0.2 s simulated" in out.stdout
    assert f"report: {tmp_path / 'index.md'}" in out.stdout
    runs = json.loads((tmp_path / "metrics.json").read_text())["runs"]
    assert [r["name"] for r in runs] == ["deluca_energy_disturbed", "seed_5_3_4_1_inverse_dynamics_kf"]
    assert runs[1]["estimation"] is not None
    for r in runs:
        assert (tmp_path / "bags" / r["name"] / "metadata.yaml").is_file()
        assert (tmp_path / "logs" / f"{r['name']}.log").is_file()
        assert r["duration_s"] >= 0.19
    # a second study into the same directory replaces the bags of the first
    again = run_compare(
        str(ROOT / "experiments" / "deluca_energy_disturbed.yaml"),
        "--duration",
        "0.1",
        "--no-animation",
        "--out",
        str(tmp_path),
    )
    assert again.returncode == 0, again.stdout + again.stderr
    (r,) = json.loads((tmp_path / "metrics.json").read_text())["runs"]
    assert r["duration_s"] < 0.15


def test_a_failing_run_is_reported_and_the_others_still_run(tmp_path):
    broken = tmp_path / "broken.yaml"
    doc = yaml.safe_load((ROOT / "experiments" / "deluca_energy.yaml").read_text())
    doc["experiment"]["name"] = "broken"
    doc["experiment"]["controller"]["kp"] = [1.0]  # wrong length: the controller refuses it
    broken.write_text(yaml.safe_dump(doc))
    out = run_compare(
        str(broken),
        str(ROOT / "experiments" / "deluca_energy.yaml"),
        "--duration",
        "0.1",
        "--no-animation",
        "--out",
        str(tmp_path / "r"),
    )
    assert out.returncode == 1, out.stdout + out.stderr
    assert "[1/2] broken: FAILED" in out.stderr
    runs = json.loads((tmp_path / "r" / "metrics.json").read_text())["runs"]
    assert [r["name"] for r in runs] == ["deluca_energy"]


def test_not_an_experiment_file_is_a_usage_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("just: text\n")
    out = run_compare(str(bad), "--out", str(tmp_path / "r"))
    assert out.returncode == 2
    assert "not an experiment file" in out.stderr


def test_a_directory_in_the_way_of_a_bag_is_not_removed(tmp_path):
    keep = tmp_path / "bags" / "deluca_energy"
    keep.mkdir(parents=True)
    (keep / "notes.txt").write_text("mine")
    out = run_compare(str(ROOT / "experiments" / "deluca_energy.yaml"), "--out", str(tmp_path))
    assert out.returncode == 2
    assert "is not a bag" in out.stderr
    assert (keep / "notes.txt").read_text() == "mine"
