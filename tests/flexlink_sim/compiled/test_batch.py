"""The population's compiled step against its numpy form (≤ 1e-12 relative per arm):
every preset, with and without variations and the disturbance, over block shapes."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_sim.simulation.population import ArmPopulation, SineDisturbance

from .test_dynamics import VARIANTS, model_of, vertical

RTOL = 1e-12
B = 37  # not a multiple of any block size below


def per_arm_relative(a: np.ndarray, b: np.ndarray) -> float:
    """The largest, over arms, of max |a − b| / max |b| within the arm (columns)."""
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-300)
    return float(np.max(np.max(np.abs(a - b), axis=0) / scale))


def random_state(rng: np.random.Generator, n: int, N: int) -> np.ndarray:
    """x ``(2N, B)``: joint angles ~1 rad, modes ~0.01, rates ~1."""
    modes = rng.normal(scale=0.01, size=(N - n, B))
    return np.concatenate([rng.normal(size=(n, B)), modes, rng.normal(size=(N, B))])


def populations(
    preset: str, varied: bool, chunk: int, gravity: bool = False
) -> tuple[ArmPopulation, ArmPopulation]:
    model = vertical(preset) if gravity else model_of(preset)
    n = model.n_links
    rng = np.random.default_rng(7)
    kwargs = {}
    if varied:
        kwargs = {
            "stiffness_scale": rng.uniform(0.6, 1.4, (n, B)),
            "damping_scale": rng.uniform(0.3, 2.0, (n, B)),
        }
        if model.params.physical:
            kwargs["payload_mass"] = rng.uniform(0.0, 0.5, B)
            kwargs["hub_inertia"] = (
                rng.uniform(0.5, 1.5, (n, B)) * np.array(model.params.hub_inertia)[:, None]
            )
    return (
        ArmPopulation(model, B, chunk=chunk, **kwargs),
        ArmPopulation(model, B, chunk=chunk, compiled=False, **kwargs),
    )


@pytest.mark.parametrize("chunk", [1, 8, 64])
@pytest.mark.parametrize("varied", [False, True])
@pytest.mark.parametrize("preset", VARIANTS)
def test_the_compiled_step_equals_the_numpy_step(preset: str, varied: bool, chunk: int) -> None:
    compiled, reference = populations(preset, varied, chunk)
    model = compiled.model
    n, N = model.n_links, model.n_coordinates
    rng = np.random.default_rng(8)
    sine = SineDisturbance(rng.normal(size=(n, B)), rng.uniform(0.0, 5.0, (n, B)), rng.uniform(0, 6, (n, B)))
    for disturbance in (None, sine):
        for _ in range(5):
            x = np.concatenate(
                [
                    rng.normal(scale=1.0, size=(n, B)),
                    rng.normal(scale=0.01, size=(N - n, B)),
                    rng.normal(size=(N, B)),
                ]
            )
            u = rng.normal(size=(n, B))
            t = float(rng.uniform(0.0, 5.0))
            got = compiled.step(t, x, u, 1e-3, disturbance)
            want = reference.step(t, x, u, 1e-3, disturbance)
            assert per_arm_relative(got, want) <= RTOL


@pytest.mark.parametrize("preset", ["deluca", "single"])
def test_the_compiled_step_equals_the_numpy_step_under_gravity(preset: str) -> None:
    compiled, reference = populations(preset, True, 16, gravity=True)
    model = compiled.model
    n, N = model.n_links, model.n_coordinates
    rng = np.random.default_rng(9)
    for _ in range(5):
        x = np.concatenate(
            [rng.normal(size=(n, B)), rng.normal(scale=0.01, size=(N - n, B)), rng.normal(size=(N, B))]
        )
        u = rng.normal(size=(n, B))
        got, want = compiled.step(0.0, x, u, 1e-3), reference.step(0.0, x, u, 1e-3)
        assert per_arm_relative(got, want) <= RTOL
        assert per_arm_relative(got, compiled.step(0.0, x, u, 1e-3)) == 0.0  # deterministic


def test_many_compiled_steps_follow_the_numpy_steps() -> None:
    """2 000 steps (2 s) of deluca with variations: the error stays at rounding level."""
    compiled, reference = populations("deluca", True, 16)
    x = np.zeros((12, B))
    x[:2] = np.array([[0.4], [-0.3]])
    a = b = x
    u = np.full((2, B), 0.05)
    for k in range(2_000):
        a = compiled.step(k * 1e-3, a, u, 1e-3)
        b = reference.step(k * 1e-3, b, u, 1e-3)
    assert per_arm_relative(a, b) <= 1e-10


@pytest.mark.parametrize("preset", ["deluca", "single"])
def test_the_compiled_rollout_equals_the_numpy_steps(preset: str) -> None:
    """500 steps of uneven size under a recorded torque, outputs C x_k: the compiled
    rollout (one call) against the numpy step in a loop."""
    compiled, reference = populations(preset, True, 16)
    model = compiled.model
    n, N = model.n_links, model.n_coordinates
    rng = np.random.default_rng(10)
    x0 = np.zeros((2 * N, B))
    x0[:n] = rng.normal(scale=0.3, size=(n, B))
    tau = rng.normal(scale=0.05, size=(500, n))
    dt = rng.uniform(0.5e-3, 1.5e-3, 500)
    C = rng.normal(size=(3, 2 * N))
    got = compiled.rollout(x0, tau, dt, C)
    want = reference.rollout(x0, tau, dt, C)
    assert got.shape == (501, 3, B)
    np.testing.assert_allclose(got[0], C @ x0, rtol=1e-13, atol=1e-15)
    assert per_arm_relative(got.reshape(-1, B), want.reshape(-1, B)) <= 1e-10


def test_a_rollout_refuses_shapes_that_do_not_fit() -> None:
    compiled, _ = populations("deluca", False, 16)
    with pytest.raises(ValueError, match="rollout needs"):
        compiled.rollout(np.zeros((12, B)), np.zeros((5, 3)), np.full(5, 1e-3), np.eye(12))
    with pytest.raises(ValueError, match="finite and > 0"):
        compiled.rollout(np.zeros((12, B)), np.zeros((2, 2)), np.array([1e-3, 0.0]), np.eye(12))
