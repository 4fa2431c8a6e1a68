"""The compiled law arithmetic against the numpy reference, on every preset."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_control.laws.sliding_mode import BOUNDARIES, SlidingModeGains, sliding_mode_torque
from flexlink_sim.compiled.dynamics import attach
from flexlink_sim.model.dynamics import NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PRESETS, load_preset

from ...conftest import within_range

RTOL = 1e-12


def models(preset: str):
    """(the reference model, the same model with its kernels attached)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        reference, compiled = build_model(load_preset(preset)), build_model(load_preset(preset))
    attach(compiled)
    return reference, compiled


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("boundary", BOUNDARIES)
def test_sliding_mode_torque_equals_the_reference(preset: str, boundary: str) -> None:
    reference, compiled = models(preset)
    n, N = reference.n_links, reference.n_coordinates
    rng = np.random.default_rng(4)
    gains = SlidingModeGains(np.full(n, 2.0), np.full(n, 0.5), np.full(n, 0.3), boundary, 0.05)
    for _ in range(20):
        q, qd = within_range(reference, rng.normal(size=N) * 0.3), rng.normal(size=N)
        ref = [rng.normal(size=n) for _ in range(3)]
        want = sliding_mode_torque(reference, q, qd, *ref, gains)
        got = sliding_mode_torque(compiled, q, qd, *ref, gains)
        assert relative(got.tau, want.tau) <= RTOL
        assert relative(got.s, want.s) <= RTOL


@pytest.mark.parametrize("preset", PRESETS)
def test_inverse_dynamics_torque_equals_the_reference(preset: str) -> None:
    reference, compiled = models(preset)
    n, N = reference.n_links, reference.n_coordinates
    rng = np.random.default_rng(6)
    gains = InverseDynamicsGains(np.full(n, 10.0), np.full(n, 4.0))
    for _ in range(20):
        q, qd = within_range(reference, rng.normal(size=N) * 0.3), rng.normal(size=N)
        ref = [rng.normal(size=n) for _ in range(3)]
        want = inverse_dynamics_torque(reference, q, qd, *ref, gains)
        got = inverse_dynamics_torque(compiled, q, qd, *ref, gains)
        assert relative(got, want) <= RTOL
