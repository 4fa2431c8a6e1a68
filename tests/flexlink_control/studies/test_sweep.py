"""flexlink_control.studies.sweep: the points of a grid or a random sample, written as experiment
files and validated before anything runs; every bad key or value is named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from flexlink_control.studies.sweep import SweepError, load_sweep, write_points
from flexlink_control.suite.experiment import load_experiment
from flexlink_sim.model.params import load_preset

ROOT = Path(__file__).resolve().parents[3]
BASE = ROOT / "experiments" / "deluca_energy_disturbed.yaml"


def sweep_file(tmp_path: Path, block: dict, base: Path = BASE) -> Path:
    doc = yaml.safe_load(base.read_text())
    doc["sweep"] = block
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_the_shipped_sweep_is_a_grid_of_nine_arms_each_with_its_robot_file(tmp_path):
    sweep = load_sweep(ROOT / "experiments" / "deluca_energy_sweep.yaml")
    assert sweep.kind == "grid"
    assert sweep.keys == ("robot.payload_mass", "robot.link_flexural_rigidity")
    assert len(sweep.points) == 9
    files = write_points(sweep, tmp_path)
    for point, file in zip(sweep.points, files, strict=True):
        exp = load_experiment(file)
        assert exp.name == point.name
        robot = load_preset(exp.preset)
        assert robot.payload_mass == point.values["robot.payload_mass"]
        assert [link.flexural_rigidity for link in robot.links] == point.values[
            "robot.link_flexural_rigidity"
        ]
        assert exp.controller == sweep.experiment.controller  # the gains kept


def test_a_grid_is_every_combination_the_first_key_slowest(tmp_path):
    block = {
        "grid": {"controller.kp": [[1.0, 0.2], [2.0, 0.4]], "setpoint": [[0.1, 0.1], [0.2, 0.2], [0.3, 0.3]]}
    }
    sweep = load_sweep(sweep_file(tmp_path, block))
    assert [p.name for p in sweep.points] == [f"deluca_energy_disturbed_{i:03d}" for i in range(6)]
    assert [p.values["controller.kp"][0] for p in sweep.points] == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    assert [p.values["setpoint"][0] for p in sweep.points] == [0.1, 0.2, 0.3] * 2
    files = write_points(sweep, tmp_path / "points")
    exp = load_experiment(files[4])
    assert exp.controller["kp"] == [2.0, 0.4]
    assert exp.setpoint == [0.2, 0.2]
    assert exp.preset == "deluca"  # nothing of the arm varies: no robot file
    assert not list((tmp_path / "points").glob("*.robot.yaml"))


def test_a_random_sample_is_seeded_and_within_its_bounds(tmp_path):
    block = {
        "random": {
            "samples": 40,
            "seed": 3,
            "uniform": {
                "robot.link_flexural_rigidity": [[0.8, 0.9], [1.2, 1.1]],
                "simulator.disturbance_amplitude": [[0.0, 0.0], [0.02, 0.02]],
                "robot.payload_mass": [0.05, 0.2],
            },
        }
    }
    a = load_sweep(sweep_file(tmp_path, block))
    b = load_sweep(sweep_file(tmp_path, block))
    assert [p.values for p in a.points] == [p.values for p in b.points]
    ei = np.array([p.values["robot.link_flexural_rigidity"] for p in a.points])
    assert np.all((ei >= [0.8, 0.9]) & (ei <= [1.2, 1.1]))
    assert ei[:, 0].std() > 0.08  # uniform on a width of 0.4: std 0.115
    payload = np.array([p.values["robot.payload_mass"] for p in a.points])
    assert np.all((payload >= 0.05) & (payload <= 0.2))
    block["random"]["seed"] = 4
    assert load_sweep(sweep_file(tmp_path, block)).points[0].values != a.points[0].values


@pytest.mark.parametrize(
    ("block", "message"),
    [
        ({"grid": {"controller.kpp": [1.0]}}, "the controller (energy_controller) has no parameter 'kpp'"),
        ({"grid": {"robot.no_such_key": [1.0]}}, "sweep.grid.robot.no_such_key: not a sweep key"),
        ({"grid": {"gains.kp": [1.0]}}, "not a sweep key"),
        ({"grid": {"contact.stiffness": [1.0]}}, "the experiment has no contact surface"),
        ({"grid": {"setpoint": []}}, "sweep.grid.setpoint: expected a non-empty list"),
        ({"grid": {"setpoint": [[0.1, 0.1]]}, "random": {}}, "exactly one of grid or random"),
        ({"sweeps": {}}, "sweep.sweeps: unknown key"),
        ({"random": {"samples": 0, "uniform": {"setpoint": [0, 1]}}}, "samples: expected an integer >= 1"),
        ({"random": {"samples": 2, "uniform": {"setpoint": [1.0, 0.0]}}}, "need finite low <= high"),
        (
            {"random": {"samples": 2, "uniform": {"setpoint": [[0, 0], [1]]}}},
            "need finite low <= high of one shape",
        ),
    ],
)
def test_a_bad_sweep_block_names_the_key(tmp_path, block, message):
    with pytest.raises(SweepError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_sweep(sweep_file(tmp_path, block))


@pytest.mark.parametrize(
    ("block", "message"),
    [
        ({"grid": {"robot.payload_mass": [0.1, -1.0]}}, "point deluca_energy_disturbed_001"),
        (
            {"grid": {"controller.kp": [[1.0, 0.2], [1.0]]}},
            "sweep key controller.kp, point deluca_energy_disturbed_001",
        ),
        ({"grid": {"simulator.max_effort": [[-1.0, 1.0]]}}, "sweep key simulator.max_effort"),
    ],
)
def test_a_bad_value_names_the_point_before_anything_runs(tmp_path, block, message):
    sweep = load_sweep(sweep_file(tmp_path, block))
    with pytest.raises(SweepError, match=message):
        write_points(sweep, tmp_path / "points")


def test_a_file_without_a_sweep_block_is_refused():
    with pytest.raises(SweepError, match="no 'sweep:' block"):
        load_sweep(BASE)


def _figure_of(sweep, monkeypatch, tmp_path):
    """sweep.png's figure for made-up metrics (the figure object, not closed yet)."""
    from flexlink_control.studies import sweep_report

    kept = []
    monkeypatch.setattr(sweep_report.plt, "close", kept.append)
    metrics = {
        "joints": {
            "final_error_rad": [0.01, 0.02],
            "steady_state_error_rms_rad": [0.0, 0.0],
            "settling_time_s": [1.0, 2.0],
        },
        "vibration": {"rms_last_5s": [0.001]},
        "torque": {"peak_Nm": [0.5, 0.1]},
    }
    results = [{"metrics": metrics} for _ in sweep.points]
    sweep_report.figure(sweep, results, tmp_path / "sweep.png")
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
    return kept[0]


def test_a_grids_second_key_is_one_named_series_per_value(tmp_path, monkeypatch):
    """The shipped 3 × 3 grid: against the payload, one series per EI (issue 35: the
    second swept key could not be told apart)."""
    sweep = load_sweep(ROOT / "experiments" / "deluca_energy_sweep.yaml")
    fig = _figure_of(sweep, monkeypatch, tmp_path)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        f"robot.link_flexural_rigidity = [{v:.4g}, {v:.4g}]" for v in (0.8, 1.0, 1.25)
    ]
    assert all(len(ax.get_lines()) == 3 for ax in fig.axes)


def test_a_random_samples_second_key_colours_the_points(tmp_path, monkeypatch):
    block = {
        "random": {
            "samples": 6,
            "seed": 1,
            "uniform": {
                "robot.payload_mass": [0.05, 0.2],
                "robot.link_flexural_rigidity": [[0.8, 0.8], [1.2, 1.2]],
            },
        }
    }
    sweep = load_sweep(sweep_file(tmp_path, block))
    fig = _figure_of(sweep, monkeypatch, tmp_path)
    first, second = sweep.keys
    assert fig.axes[0].get_xlabel() == first + ("[0]" if first == "robot.link_flexural_rigidity" else "")
    colour_bar = fig.axes[-1]
    assert colour_bar.get_ylabel() == second + ("[0]" if second == "robot.link_flexural_rigidity" else "")
    assert len(fig.axes) == 6  # five metrics and the colour bar
