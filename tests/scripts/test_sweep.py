"""scripts/sweep.py: every point of a sweep through the suite in lockstep, as jobs on a
LocalCluster of two workers, and one table of the results."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from ros_harness import fresh_domain_id
from script_module import run_script

ROOT = Path(__file__).resolve().parents[2]


def test_a_gain_grid_runs_every_point_and_tabulates_it(tmp_path):
    doc = yaml.safe_load((ROOT / "experiments" / "deluca_energy_disturbed.yaml").read_text())
    doc["experiment"]["name"] = "gains"
    doc["sweep"] = {"grid": {"controller.kp": [[1.9, 0.3], [3.8, 0.6]], "robot.payload_mass": [0.1, 0.2]}}
    file = tmp_path / "gains.yaml"
    file.write_text(yaml.safe_dump(doc))
    first = fresh_domain_id(span=2)
    out = run_script(
        "sweep", str(file), "--duration", "0.4", "--workers", "2", "--out", str(tmp_path / "out"),
        "--domain-ids", f"{first}-{first + 1}", timeout=400,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    assert "sweep: gains: 4 points (controller.kp, robot.payload_mass), 0.4 s each" in out.stdout
    assert "sweep: 4/4 done, 0 running, 0 failed" in out.stdout
    result = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert result["keys"] == ["controller.kp", "robot.payload_mass"]
    points = result["points"]
    assert [p["name"] for p in points] == [f"gains_{i:03d}" for i in range(4)]
    for p in points:
        assert p["error"] is None
        assert p["metrics"]["duration_s"] >= 0.39
        assert (tmp_path / "out" / "bags" / p["name"] / "metadata.yaml").is_file()
    peak = [p["metrics"]["torque"]["peak_Nm"][0] for p in points]
    assert peak[2] > 1.5 * peak[0]  # twice the gain: more torque for the same error
    assert points[1]["metrics"]["preset"].endswith("gains_001.robot.yaml")  # its own arm
    table = (tmp_path / "out" / "sweep.md").read_text()
    assert "| gains_003 | [3.8, 0.6] | 0.2 |" in table
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 10_000


def test_list_writes_the_points_and_runs_nothing(tmp_path):
    out = run_script(
        "sweep", str(ROOT / "experiments" / "deluca_energy_sweep.yaml"), "--list", "--out", str(tmp_path)
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert (
        "deluca_energy_sweep_008: robot.payload_mass = 0.2, robot.link_flexural_rigidity = [1.25, 1.25]"
        in (out.stdout)
    )
    assert len(list((tmp_path / "points").glob("*.robot.yaml"))) == 9
    assert not (tmp_path / "bags").exists()


def test_a_bad_point_is_a_usage_error_before_anything_runs(tmp_path):
    doc = yaml.safe_load((ROOT / "experiments" / "deluca_energy_disturbed.yaml").read_text())
    doc["sweep"] = {"grid": {"robot.payload_mass": [0.1, -0.5]}}
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(doc))
    out = run_script("sweep", str(file), "--out", str(tmp_path / "out"))
    assert out.returncode == 2, out.stdout + out.stderr
    assert "point deluca_energy_disturbed_001" in out.stderr
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "out" / "bags").exists()
