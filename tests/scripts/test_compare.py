"""scripts/compare.py: the study runs experiments through the suite and writes one report;
its runs are the same bags serially and on a LocalCluster of two workers."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import yaml
from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader
from script_module import run_script

from flexlink_control.cli import compare

ROOT = Path(__file__).resolve().parents[2]


def run_compare(*args: str) -> subprocess.CompletedProcess[str]:
    """Serial: every run in the test's own domain (``--domain-id``)."""
    return run_script("compare", *args, "--serial", timeout=400, domain_id=fresh_domain_id())


#: what a lockstep run records that is not the run's physics: its log, the parameter
#: events, the diagnostics (wall-clock figures: real-time factor, CPU)
NOT_DETERMINISTIC = {"/rosout", "/parameter_events", "/diagnostics"}


def recorded(bag: Path) -> dict[str, list[bytes]]:
    """Every message of ``bag`` as bytes, topic by topic, in the order recorded."""
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(bytes(raw))
    return out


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
    assert (
        "compare: 2 runs, 0.4 s simulated in all, lockstep, in the real-time host each, serially"
        in out.stdout
    )
    assert "compare: deluca_energy_disturbed: done in" in out.stdout
    assert "compare: seed_5_3_4_1_inverse_dynamics_kf: done in" in out.stdout
    assert "compare: 2/2 done, 0 running, 0 failed" in out.stdout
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
    assert "compare: broken: attempt 1 failed, retrying: broken: launch.py exited" in out.stdout
    assert "compare: broken: FAILED after 2 attempts" in out.stdout
    assert "compare: 1 run(s) failed: broken" in out.stderr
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


def test_a_study_on_two_workers_records_the_same_bags_and_metrics_as_serially(tmp_path):
    """Lockstep determinism across backends: each run on a worker of a LocalCluster, in a
    domain leased for it, gives the serial run's bags to the byte (every topic but the
    logs and the wall-clock diagnostics) and the same metrics."""
    experiments = [
        str(ROOT / "experiments" / "deluca_sliding_mode_kf.yaml"),
        str(ROOT / "experiments" / "seed_5_2_5_1_inverse_dynamics_disturbed.yaml"),
        str(ROOT / "experiments" / "single_energy.yaml"),
    ]
    common = [*experiments, "--duration", "0.5", "--no-animation"]
    serial = run_compare(*common, "--out", str(tmp_path / "serial"))
    assert serial.returncode == 0, serial.stdout + serial.stderr
    first = fresh_domain_id(span=2)
    cluster = run_script(
        "compare", *common, "--out", str(tmp_path / "cluster"), "--workers", "2",
        "--domain-ids", f"{first}-{first + 1}", timeout=400,
    )  # fmt: skip
    assert cluster.returncode == 0, cluster.stdout + cluster.stderr
    assert "on a LocalCluster of 2 worker processes" in cluster.stdout
    assert "compare: 3/3 done, 0 running, 0 failed" in cluster.stdout
    done = [line for line in cluster.stdout.splitlines() if ": done in " in line and line.endswith(")")]
    workers = {line.rsplit("(", 1)[-1].rstrip(")") for line in done}
    assert len(workers) == 2, cluster.stdout  # both workers ran some
    names = ["deluca_sliding_mode_kf", "seed_5_2_5_1_inverse_dynamics_disturbed", "single_energy"]
    for name in names:
        a, b = recorded(tmp_path / "serial" / "bags" / name), recorded(tmp_path / "cluster" / "bags" / name)
        assert set(a) == set(b), name
        for topic in sorted(set(a) - NOT_DETERMINISTIC):
            assert a[topic] == b[topic], (name, topic, len(a[topic]), len(b[topic]))
        assert len(a["/joint_states"]) >= 500, name
    runs = {}
    for where in ("serial", "cluster"):
        runs[where] = json.loads((tmp_path / where / "metrics.json").read_text())["runs"]
    assert [r["name"] for r in runs["serial"]] == [r["name"] for r in runs["cluster"]] == names
    for a, b in zip(runs["serial"], runs["cluster"], strict=True):
        for section in ("joints", "vibration", "torque", "model_validity", "estimation", "diverged"):
            assert a[section] == b[section], (a["name"], section)
