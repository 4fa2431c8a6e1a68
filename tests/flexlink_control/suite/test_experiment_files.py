"""flexlink_control.suite.experiment: a file a law reads is named relative to the
experiment file, as a robot file is."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexlink_control.suite.experiment import load_experiment

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[3]


def test_a_relative_policy_file_is_relative_to_the_experiment_file(tmp_path, monkeypatch):
    shipped = load_experiment(ROOT / "experiments" / "deluca_policy.yaml")
    assert shipped.controller["policy_file"] == str(
        ROOT / "experiments" / "policies" / "deluca_ars_linear.npz"
    )
    assert Path(shipped.controller["policy_file"]).is_file()
    text = (ROOT / "experiments" / "deluca_policy.yaml").read_text()
    absolute = tmp_path / "elsewhere.yaml"
    absolute.write_text(text.replace("policies/deluca_ars_linear.npz", "/abs/p.npz"))
    monkeypatch.chdir(tmp_path)  # not the current directory's
    assert load_experiment(absolute).controller["policy_file"] == "/abs/p.npz"
    empty = tmp_path / "empty.yaml"
    empty.write_text(text.replace("policies/deluca_ars_linear.npz", "''"))
    assert load_experiment(empty).controller["policy_file"] == ""
