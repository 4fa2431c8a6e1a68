"""scripts/model_study.py (the model-level study, no ROS) runs and writes its outputs."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run_study(out, duration):
    return subprocess.run(
        [sys.executable, "-m", "flexlink_control.cli.model_study", "--out", str(out), "--duration", duration],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_study_writes_metrics_and_figures(tmp_path):
    out = run_study(tmp_path, "6")
    assert out.returncode == 0, out.stderr
    rows = json.loads((tmp_path / "metrics.json").read_text())
    names = [r["experiment"] for r in rows]
    assert "book_5_2_5_1" in names
    assert "deluca_ramp" in names
    for row in rows:
        assert Path(row["figure"]).is_file()
    by_name = {r["experiment"]: r for r in rows}
    assert by_name["deluca_step"]["diverged_at_s"] is not None  # a step bends the links too far
    assert by_name["deluca_ramp"]["diverged_at_s"] is None
    assert "| experiment |" in (tmp_path / "metrics.md").read_text()


def test_study_rejects_a_too_short_duration(tmp_path):
    out = run_study(tmp_path, "2")
    assert out.returncode == 2
    assert "--duration" in out.stderr
