"""The compiled dynamics against the numpy reference: every preset, random states,
disturbances, substeps (≤ 1e-12 relative), and the simulator on either."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexlink_sim.compiled.dynamics import CompiledDynamics, attach, pack_contact
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import build_model, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import PRESETS, load_preset
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

from ...conftest import model_of as shared_model_of
from ...conftest import within_range

RTOL = 1e-12


#: every preset, and the physical ones with the geometric stiffness switched the other way
VARIANTS = (*PRESETS, "deluca+geometric", "single-geometric")


def model_of(preset: str):
    return shared_model_of(preset)


def vertical(preset: str):
    """The preset's arm in a vertical plane (g = 9.81 m/s²): the presets are horizontal.
    The geometric stiffness is not implemented with gravity: ``name-geometric`` is off."""
    params = load_preset(preset.partition("-")[0].partition("+")[0])
    return build_model(dataclasses.replace(params, gravity=9.81, geometric_stiffness=False))


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("preset", VARIANTS)
def test_one_rk4_step_equals_the_numpy_form(preset: str) -> None:
    model = model_of(preset)
    compiled = CompiledDynamics(model)
    n, N = model.n_links, model.n_coordinates
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.normal(size=2 * N) * np.r_[np.full(n, 1.0), np.full(N - n, 0.01), np.full(N, 0.5)]
        tau = rng.normal(size=n)
        noise = rng.normal(size=n) * 0.1
        rows = rng.normal(size=(4, n))
        t0, h, substeps = float(rng.uniform(0, 5)), 5e-4, int(rng.integers(1, 4))
        got, ok = compiled.rk4(x, tau, noise, rows, t0, h, substeps)
        assert ok

        def f(t: float, y: np.ndarray, tau: np.ndarray, rows: np.ndarray, noise: np.ndarray) -> np.ndarray:
            applied = tau + rows[0] + rows[1] * np.cos(rows[2] * t + rows[3]) + noise
            return dynamics(t, y, applied, model)

        want = x
        for s in range(substeps):
            want = rk4_step(f, t0 + s * h, want, h, tau, rows, noise)
        assert relative(got, want) <= RTOL


@pytest.mark.parametrize("gravity", [False, True])
@pytest.mark.parametrize("preset", [p for p in VARIANTS if model_of(p).params.physical])
def test_mass_matrix_and_bias_equal_the_expansion(preset: str, gravity: bool) -> None:
    model = vertical(preset) if gravity else model_of(preset)
    assert (model.expansion.gravity != 0.0) == gravity
    compiled = CompiledDynamics(model)
    N = model.n_coordinates
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, qd = rng.normal(size=N), rng.normal(size=N) * 3.0
        M, h = compiled.mass_matrix_and_bias(q, qd)
        M_ref, h_ref = model.mass_matrix_and_bias(q, qd)
        assert relative(M, M_ref) <= RTOL
        assert relative(h, h_ref) <= RTOL


def test_a_state_that_is_not_finite_fails_the_solve_and_diverges_the_simulator() -> None:
    model = model_of("deluca")
    compiled = CompiledDynamics(model)
    N = model.n_coordinates
    x = np.zeros(2 * N)
    x[model.n_links] = np.nan
    _, ok = compiled.rk4(x, np.zeros(2), np.zeros(2), np.zeros((4, 2)), 0.0, 1e-3, 1)
    assert not ok  # M(q) is not positive definite (not even a number)
    n = model.n_links
    config = SimConfig(
        1e-3, np.zeros(2 * N), np.ones(n), (), Disturbance.none(n), MeasurementNoise.none(n, 0)
    )
    sim = Simulator(model, config)
    assert sim.step(np.zeros(2))
    assert not sim.step(np.array([np.nan, 0.0]))
    assert sim.diverged == "state is not finite"
    assert sim.diverged_at == pytest.approx(2e-3)  # the state of step 2 left the bounds
    assert not sim.step(np.zeros(2))  # time runs on, the divergence keeps its time
    assert sim.diverged_at == pytest.approx(2e-3)
    sim.reset()
    assert sim.diverged is None
    assert sim.diverged_at is None


@pytest.mark.parametrize("preset", VARIANTS)
def test_the_simulator_steps_alike_compiled_and_in_numpy(preset: str) -> None:
    model = model_of(preset)
    n, N = model.n_links, model.n_coordinates
    x0 = np.zeros(2 * N)
    x0[:n] = 0.2
    d = Disturbance(np.full(n, 0.01), np.full(n, 0.3), np.ones(n), np.zeros(n), np.full(n, 0.01))
    config = SimConfig(1e-3, x0, np.full(n, 10.0), (), d, MeasurementNoise.none(n, 0), substeps=2, seed=3)
    fast, slow = Simulator(model, config), Simulator(model, config, compiled=False)
    assert fast.compiled is not None
    assert slow.compiled is None
    tau = np.linspace(0.1, -0.1, n)
    for _ in range(200):
        assert fast.step(tau)
        assert slow.step(tau)
    assert relative(fast.x, slow.x) <= 1e-10  # 200 steps: the rounding differences add up


def surface_through_tip(model, q: np.ndarray, depth: float, damping: float) -> ContactSurface:
    """A plane whose inward normal points along the tip's x axis, ``depth`` [m] behind the
    tip at q (the tip penetrates by ``depth``)."""
    p = model.kinematics.tip_position(q)
    return ContactSurface(p - np.array([depth, 0.0]), np.array([1.0, 0.0]), 2000.0, damping)


@pytest.mark.parametrize("preset", VARIANTS)
def test_the_tip_kernel_equals_the_kinematics(preset: str) -> None:
    model = model_of(preset)
    compiled = CompiledDynamics(model, ("tip",))
    rng = np.random.default_rng(13)
    n, N = model.n_links, model.n_coordinates
    for _ in range(30):
        q = np.r_[rng.normal(size=n), rng.normal(scale=0.02, size=N - n)]
        p, J = compiled.tip(q)
        p_ref, J_ref = model.kinematics.tip(q)
        assert relative(p, p_ref) <= RTOL
        assert relative(J, J_ref) <= RTOL


@pytest.mark.parametrize("damping", [0.0, 5.0])
@pytest.mark.parametrize("preset", VARIANTS)
def test_one_rk4_step_in_contact_equals_the_numpy_form(preset: str, damping: float) -> None:
    model = model_of(preset)
    compiled = CompiledDynamics(model, ("rk4",))
    n, N = model.n_links, model.n_coordinates
    rng = np.random.default_rng(17)
    for depth in (-1e-3, 2e-3, 1e-2):  # free (in front of the plane), touching, pressing
        x = np.r_[rng.normal(size=n) * 0.5, rng.normal(scale=0.01, size=N - n), rng.normal(size=N) * 0.3]
        surface = surface_through_tip(model, x[:N], depth, damping)
        tau = rng.normal(size=n)
        got, ok = compiled.rk4(x, tau, np.zeros(n), np.zeros((4, n)), 0.0, 5e-4, 1, pack_contact(surface))
        assert ok
        want = rk4_step(dynamics, 0.0, x, 5e-4, tau, model, surface)
        assert relative(got, want) <= RTOL
        if depth > 0:  # the surface pushes: the step differs from free motion
            free, _ = compiled.rk4(x, tau, np.zeros(n), np.zeros((4, n)), 0.0, 5e-4, 1)
            assert relative(free, want) > 1e-9


@pytest.mark.parametrize("preset", VARIANTS)
def test_the_simulator_in_contact_steps_alike_compiled_and_in_numpy(preset: str) -> None:
    model = model_of(preset)
    n, N = model.n_links, model.n_coordinates
    x0 = np.zeros(2 * N)
    x0[:n] = 0.2
    config = SimConfig(1e-3, x0, np.full(n, 10.0), (), Disturbance.none(n), MeasurementNoise.none(n, 0))
    tau = np.full(n, 0.5)
    free = Simulator(model, config)
    start = free.tip()[0]
    for _ in range(50):
        free.step(tau)
    path = free.tip()[0] - start  # a plane across the tip's free path, halfway along it
    surface = ContactSurface(start + 0.5 * path, path / np.linalg.norm(path), 2000.0, 3.0)
    config = dataclasses.replace(config, contact=surface)
    fast, slow = Simulator(model, config), Simulator(model, config, compiled=False)
    assert fast.compiled is not None
    pushed = False
    for _ in range(200):
        stepped = fast.step(tau)
        assert slow.step(tau) == stepped
        if not stepped:  # the book's non-physical M does not survive a stiff contact: alike
            assert model_of(preset).params.physical is False
            assert fast.diverged == slow.diverged
            break
        p, force = fast.tip()
        p_ref, force_ref = slow.tip()
        assert relative(p, p_ref) <= 1e-9
        np.testing.assert_allclose(force, force_ref, rtol=1e-6, atol=1e-9)
        pushed |= bool(np.any(force != 0.0))
    assert pushed  # the run did touch the surface
    assert relative(fast.x, slow.x) <= 1e-9


@pytest.mark.parametrize("preset", VARIANTS)
def test_joint_dynamics_of_one_arm_equal_the_batched_reference(preset: str) -> None:
    """θ̈ = f + g τ: compiled (assumed modes) or from M⁻¹ formed once (constant M), against
    the batch form's Cholesky solve, which has neither fast path."""
    from flexlink_sim.model.dynamics import joint_dynamics

    model = model_of(preset)
    N = model.n_coordinates
    if model.params.physical:
        model = build_model(model.params)  # a model of its own: attach() attaches
        attach(model)
    rng = np.random.default_rng(8)
    q, qd = rng.normal(size=(N, 3)) * 0.5, rng.normal(size=(N, 3))
    q = np.stack([within_range(model, q[:, b]) for b in range(3)], axis=1)
    f_ref, g_ref = joint_dynamics(model, q, qd)
    for b in range(3):
        f, g = joint_dynamics(model, q[:, b], qd[:, b])
        assert relative(f, f_ref[:, b]) <= RTOL
        g_b = g_ref if g_ref.ndim == 2 else g_ref[:, :, b]
        assert relative(g, g_b) <= RTOL
        if model.params.physical:
            M, h = model.mass_matrix_and_bias(q[:, b], qd[:, b])  # compiled once attached
            M_ref, h_ref = model.expansion.mass_matrix_and_bias(q[:, b], qd[:, b])
            assert relative(M, M_ref) <= RTOL
            assert relative(h, h_ref) <= RTOL


def test_a_model_uses_only_the_kernels_warmed_for_it() -> None:
    model = model_of("deluca")
    compiled = attach(model, "rk4")
    assert model.kernel("rk4") is compiled
    assert model.kernel("mass_matrix_and_bias") is None  # not warm: the expansion answers
    q, qd = np.full(6, 0.1), np.full(6, 0.2)
    M, h = model.mass_matrix_and_bias(q, qd)
    M_ref, h_ref = model.expansion.mass_matrix_and_bias(q, qd)
    assert np.array_equal(M, M_ref)
    assert np.array_equal(h, h_ref)
    assert attach(model, "mass_matrix_and_bias") is compiled
    assert model.kernel("mass_matrix_and_bias") is compiled
    with pytest.raises(ValueError, match="no compiled kernel"):
        attach(model, "rk5")
