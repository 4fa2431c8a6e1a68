"""Shared fixtures: built models of every preset (building solves the mode shapes once)."""

import dataclasses
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PRESETS, load_preset

_MODELS: dict[str, ArmModel] = {}


#: the physical presets and each with its geometric stiffness switched the other way
PHYSICAL_VARIANTS = ("deluca", "single", "deluca+geometric", "single-geometric")


def model_of(name: str) -> ArmModel:
    """A preset's model; ``name+geometric`` / ``name-geometric``: with the geometric
    stiffness on / off whatever the preset says."""
    if name not in _MODELS:
        preset, sign, _ = name.partition("+") if "+" in name else name.partition("-")
        params = load_preset(preset)
        if sign:
            params = dataclasses.replace(params, geometric_stiffness=sign == "+")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)
            _MODELS[name] = build_model(params)
    return _MODELS[name]


def within_range(model: ArmModel, q: np.ndarray, max_tip_slope: float = 0.5) -> np.ndarray:
    """q with its modal part scaled so that no link-tip slope exceeds ``max_tip_slope``
    [rad], for a model with the geometric stiffness: its M keeps the foreshortening to
    second order in v and is positive definite up to slopes of ~1 rad (random modal
    amplitudes of 0.3 are several radians on ``single``); other models: q unchanged."""
    if not model.params.geometric_stiffness:
        return q
    q = np.array(q, dtype=float)
    slope = float(np.abs(model.kinematics.tip_slopes(q[: model.n_coordinates])).max())
    q[model.n_links : model.n_coordinates] *= min(1.0, max_tip_slope / max(slope, 1e-300))
    return q


@pytest.fixture(params=PRESETS)
def any_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture(params=PHYSICAL_VARIANTS)
def physical_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture
def deluca() -> ArmModel:
    return model_of("deluca")


@pytest.fixture
def book() -> ArmModel:
    return model_of("book")


@pytest.fixture(scope="session")
def importable_by_workers() -> Iterator[None]:
    """Dask workers that can import the test modules as pytest names them (``tests.…``:
    dask sends a function by reference), from any working directory: a worker process
    spawned while this is in effect starts with this process's ``sys.path``."""
    root = str(Path(__file__).resolve().parents[1])
    sys.path.insert(0, root)
    yield
    sys.path.remove(root)
