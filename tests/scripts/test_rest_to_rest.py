"""scripts/rest_to_rest.py: the rest-to-rest study's command line, on a small selection."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = ("-m", "flexlink_control.cli.rest_to_rest")


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *SCRIPT, *args], capture_output=True, text=True, timeout=300, check=False
    )


def test_a_zv_shaped_move_leaves_a_fraction_of_the_unshaped_vibration(tmp_path):
    """single, inverse dynamics: the same 0.5 s move; ZV ends 0.143 s later (half the
    damped period of the 3.49 Hz mode) and leaves < 5 % of the residual tip vibration."""
    out = run(
        "--out",
        str(tmp_path),
        "--presets",
        "single",
        "--controllers",
        "inverse_dynamics",
        "--shapers",
        "none",
        "zv",
    )
    assert out.returncode == 0, out.stderr
    runs = {r["shaper"]: r for r in json.loads((tmp_path / "metrics.json").read_text())}
    assert set(runs) == {"", "zv"}
    assert runs[""]["move_time_s"] == pytest.approx(0.5)
    assert runs["zv"]["shaper_delay_s"] == pytest.approx(1 / (2 * 3.4917 * (1 - 0.01**2) ** 0.5), rel=1e-3)
    assert runs["zv"]["residual_tip_rms_m"] < 0.05 * runs[""]["residual_tip_rms_m"]
    assert runs["zv"]["peak_torque_nm"][0] < runs[""]["peak_torque_nm"][0]
    assert not runs["zv"]["left_model"]
    assert (tmp_path / "single_inverse_dynamics.png").stat().st_size > 0
    table = (tmp_path / "metrics.md").read_text()
    assert "| single | inverse_dynamics | zv |" in table


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--presets", "book"], "no move for 'book'"),
        (["--shapers", "ei"], "'ei' is not none"),
        (["--presets", "single", "--controllers", "force"], "none of them applies"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(tmp_path, args, message):
    out = run("--out", str(tmp_path), *args)
    assert out.returncode == 2
    assert message in out.stderr
