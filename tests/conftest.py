"""Shared fixtures: built models of every preset (building solves the mode shapes once)."""

import warnings

import pytest

from flexlink_sim.model import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.params import PRESETS, load_preset

_MODELS: dict[str, ArmModel] = {}


def model_of(name: str) -> ArmModel:
    if name not in _MODELS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)
            _MODELS[name] = build_model(load_preset(name))
    return _MODELS[name]


@pytest.fixture(params=PRESETS)
def any_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture(params=["deluca", "single"])
def physical_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture
def deluca() -> ArmModel:
    return model_of("deluca")


@pytest.fixture
def book() -> ArmModel:
    return model_of("book")
