"""Shared fixtures: built models of every preset (building solves the mode shapes once)."""

import dataclasses
import warnings

import pytest

from flexlink_sim.model import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.params import PRESETS, load_preset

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
