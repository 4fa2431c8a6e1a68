"""``python -m flexlink_sim info``: the command a user inspects a robot with."""

import json
import subprocess
import sys

import pytest

from flexlink_sim.params import PRESETS, preset_path

KEYS = {
    "preset",
    "n_links",
    "modes_per_link",
    "modal_frequencies_hz",
    "mass_matrix_eigenvalues",
    "positive_definite",
    "warnings",
}


def run_info(*args):
    return subprocess.run(
        [sys.executable, "-m", "flexlink_sim", "info", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


@pytest.mark.parametrize("preset", PRESETS)
def test_json_has_the_documented_keys(preset):
    out = run_info("--preset", preset, "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert set(info) >= KEYS
    assert info["preset"] == preset
    assert len(info["modal_frequencies_hz"]) == info["n_links"] == len(info["modes_per_link"])
    assert [len(f) for f in info["modal_frequencies_hz"]] == info["modes_per_link"]
    assert len(info["mass_matrix_eigenvalues"]) == info["n_links"] + sum(info["modes_per_link"])


def test_book_reports_indefinite_inertia():
    info = json.loads(run_info("--preset", "book", "--json").stdout)
    assert info["positive_definite"] is False
    assert sum(e < 0 for e in info["mass_matrix_eigenvalues"]) == 2
    assert any("not positive definite" in w and "-1.849" in w for w in info["warnings"])


def test_deluca_frequencies_are_the_published_ones():
    """De Luca & Siciliano (1991) report 0.48, 1.80 Hz (link 1) and 2.18, 15.91 Hz (link 2)."""
    info = json.loads(run_info("--preset", "deluca", "--json").stdout)
    assert info["positive_definite"] is True
    assert info["warnings"] == []
    f = info["modal_frequencies_hz"]
    assert f[0] == pytest.approx([0.48, 1.80], abs=0.005)
    assert f[1] == pytest.approx([2.18, 15.91], abs=0.005)


def test_a_yaml_path_works_and_text_output_is_readable(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(preset_path("single").read_text().replace("name: single", "name: mine"))
    info = json.loads(run_info("--preset", str(path), "--json").stdout)
    assert info["preset"] == str(path)
    assert info["n_links"] == 1
    text = run_info("--preset", str(path))
    assert text.returncode == 0
    assert "link 1" in text.stdout
    assert "Hz" in text.stdout


def test_bad_preset_is_a_clear_error_and_nonzero_exit(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(preset_path("single").read_text().replace("link_density: [0.155]", "link_density: [-1]"))
    out = run_info("--preset", str(path))
    assert out.returncode == 2
    assert "robot.link_density[0]" in out.stderr
    assert "Traceback" not in out.stderr
    missing = run_info("--preset", "nonexistent")
    assert missing.returncode == 2
    assert "book, deluca, single" in missing.stderr
