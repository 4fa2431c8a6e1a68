"""``python -m flexlink_sim info``: the command a user inspects a robot with."""

import json
import subprocess
import sys

import pytest

from flexlink_sim.model.params import PRESETS, preset_path

KEYS = {
    "preset",
    "n_links",
    "modes_per_link",
    "link_frequencies_hz",
    "link_damping_ratios",
    "geometric_stiffness",
    "assembled_modes",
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
    assert len(info["link_frequencies_hz"]) == info["n_links"] == len(info["modes_per_link"])
    assert [len(f) for f in info["link_frequencies_hz"]] == info["modes_per_link"]
    arm = info["assembled_modes"]
    assert set(arm) == {"joint_angles_rad", "joints_locked", "joints_free", "joints_locked_spinning"}
    for key in ("joints_locked", "joints_free", "joints_locked_spinning"):
        assert set(arm[key]) >= {"frequencies_hz", "damping_ratios", "unstable_growth_rates_1_s", "stable"}
    assert len(arm["joints_locked"]["frequencies_hz"]) == sum(info["modes_per_link"])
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
    f = info["link_frequencies_hz"]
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


def test_spin_rate_and_joint_angles_set_the_assembled_analysis():
    """deluca's linear model turns unstable between 4.0 and 4.4 rad/s; with the joints
    locked at rest it has 0.438 Hz first (an independent evaluation)."""
    info = json.loads(run_info("--preset", "deluca", "--json", "--spin-rate", "4.4").stdout)
    arm = info["assembled_modes"]
    assert info["geometric_stiffness"] is False
    assert arm["joints_locked"]["frequencies_hz"][0] == pytest.approx(0.438, abs=1e-3)
    spinning = arm["joints_locked_spinning"]
    assert spinning["spin_rate_rad_s"] == 4.4
    assert spinning["stable"] is False
    assert spinning["unstable_growth_rates_1_s"][0] > 0.5
    bent = json.loads(run_info("--preset", "deluca", "--json", "--joint-angles", "0,1.5").stdout)
    assert bent["assembled_modes"]["joint_angles_rad"] == [0.0, 1.5]
    assert bent["assembled_modes"]["joints_free"]["frequencies_hz"] != arm["joints_free"]["frequencies_hz"]
    text = run_info("--preset", "single", "--spin-rate", "5")
    assert "joint 1 spinning" in text.stdout
    assert "Ω = 5 rad/s" in text.stdout
    assert "geometric stiff.  on" in text.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--spin-rate", "nan"], "--spin-rate must be finite"),
        (["--spin-rate", "fast"], "invalid float value"),
        (["--joint-angles", "0"], "--joint-angles needs 2 finite values"),
        (["--joint-angles", "0,x"], "not a comma-separated list"),
    ],
)
def test_bad_analysis_arguments_are_clear_errors(args, message):
    out = run_info("--preset", "deluca", *args)
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr


def test_modes_per_link_overrides_the_file(capsys):
    """One count for every link, or one per link; a bad one is a clear error (exit 2)."""
    from flexlink_sim import info

    assert info.main(["--preset", "deluca", "--modes-per-link", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["modes_per_link"] == [3, 3]
    assert info.main(["--preset", "deluca", "--modes-per-link", "2,4", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["modes_per_link"] == [2, 4]
    assert len(shown["assembled_modes"]["joints_locked"]["frequencies_hz"]) == 6
    assert info.main(["--preset", "deluca", "--modes-per-link", "11"]) == 2
    assert "each count must be in 1 … 10, got [11]" in capsys.readouterr().err
    assert info.main(["--preset", "deluca", "--modes-per-link", "2,2,2"]) == 2
    assert "one value or 2 (one per link), got 3" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        info.main(["--preset", "deluca", "--modes-per-link", "two"])
    assert "not a comma-separated list of integers" in capsys.readouterr().err
