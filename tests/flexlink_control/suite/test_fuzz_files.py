"""Fuzz: an experiment file and a robot file, mutated, through ``launch.py --print-params``
(every check the launcher makes before any node starts, in this process).

Mutations (tests/fuzz_strategies.py): one key of the document given a weird value
(None, NaN, ±inf, 1e-300, 1e308, 2⁷⁰, text, lists, mappings), deleted, or beside a
misspelt twin; or the file's bytes truncated, overwritten or spliced. Each case is
accepted (exit 0) or refused on one line with exit 2, never a traceback.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from in_process import main_here

from flexlink_control.cli import launch
from fuzz_strategies import FUZZ, mutated, mutated_document

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENT = ROOT / "experiments" / "deluca_sliding_mode_kf.yaml"  # simulator, estimator, controller keys
ROBOT = ROOT / "experiments" / "robots" / "arm3.yaml"
ROBOT_EXPERIMENT = ROOT / "experiments" / "arm3_energy.yaml"

pytestmark = pytest.mark.unit  # nothing starts: launch.main in this process


def _launch_prints_or_refuses(experiment: Path, out: Path) -> None:
    got = main_here(launch.main, str(experiment), "--lockstep", "--print-params", str(out))
    assert got.returncode in (0, 2), (got.returncode, got.stdout, got.stderr)
    if got.returncode == 2:
        lines = got.stderr.strip().splitlines()
        assert len(lines) == 1, got.stderr
        assert lines[0].startswith("launch: "), got.stderr


def _document(path: Path) -> object:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


@settings(FUZZ, max_examples=120)
@given(mutated_document(_document(EXPERIMENT)))
def test_an_experiment_with_one_key_mutated_is_accepted_or_one_line(doc):
    with tempfile.TemporaryDirectory() as tmp:
        exp = Path(tmp) / "exp.yaml"
        exp.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
        _launch_prints_or_refuses(exp, Path(tmp) / "params")


@settings(FUZZ, max_examples=60)
@given(st.data())
def test_an_experiment_file_with_its_bytes_mutated_is_accepted_or_one_line(data):
    raw = data.draw(mutated(EXPERIMENT.read_bytes()))
    with tempfile.TemporaryDirectory() as tmp:
        exp = Path(tmp) / "exp.yaml"
        exp.write_bytes(raw)
        _launch_prints_or_refuses(exp, Path(tmp) / "params")


@settings(FUZZ, max_examples=120)
@given(mutated_document(_document(ROBOT)))
def test_a_robot_file_with_one_key_mutated_is_accepted_or_one_line(doc):
    with tempfile.TemporaryDirectory() as tmp:
        robots = Path(tmp) / "robots"
        robots.mkdir()
        (robots / "arm3.yaml").write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
        exp = Path(tmp) / "exp.yaml"
        exp.write_text(
            ROBOT_EXPERIMENT.read_text(encoding="utf-8"), encoding="utf-8"
        )  # preset: robots/arm3.yaml
        _launch_prints_or_refuses(exp, Path(tmp) / "params")
