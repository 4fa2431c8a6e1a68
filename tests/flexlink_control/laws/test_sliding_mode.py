"""Sliding-mode control (5.64–5.78): a hand-computed case and the reaching condition (5.70)."""

import numpy as np
import pytest

from flexlink_control.laws.sliding_mode import SlidingModeGains, sliding_mode_torque
from flexlink_sim.model.dynamics import dynamics
from flexlink_sim.model.integrators import rk4_step


def test_hand_computed_law_on_the_book(book):
    rng = np.random.default_rng(0)
    q, qd = rng.normal(size=6), rng.normal(size=6)
    gains = SlidingModeGains(np.array([2.0, 3.0]), np.array([0.5, 0.5]), np.array([0.1, 0.2]))
    theta_d, thd_d, thdd_d = np.array([1.0, 1.4]), np.array([0.1, 0.0]), np.array([0.0, 0.2])
    N = np.linalg.inv(book.mass_matrix(q))
    f = N[:2] @ (-book.damping @ qd - book.stiffness @ q)  # F = G = 0 for the book (5.65)
    g = N[:2, :2]  # (5.64): g_i = N11(i, :)
    e, ed = q[:2] - theta_d, qd[:2] - thd_d
    s = ed + gains.lam * e
    expected = np.linalg.solve(g, thdd_d - f - gains.lam * ed - (gains.delta_f + gains.eta) * np.sign(s))
    out = sliding_mode_torque(book, q, qd, theta_d, thd_d, thdd_d, gains)
    np.testing.assert_allclose(out.tau, expected, rtol=1e-12)
    np.testing.assert_allclose(out.s, s)
    np.testing.assert_allclose(out.f_hat, f)


def test_reaching_condition_holds_under_the_seeds_disturbance_on_the_book(book):
    """d_i = 0.3 cos t enters as g d, so |f − f̂| ≤ ΔF = |g|·0.3 (constant M): with
    k = ΔF + η, s_i ṡ_i ≤ −η_i |s_i| along the run (5.70), away from s = 0."""
    g = np.linalg.inv(book.mass_matrix(np.zeros(6)))[:2, :2]
    gains = SlidingModeGains(np.array([2.0, 2.0]), np.array([2.0, 2.0]), np.abs(g) @ np.array([0.3, 0.3]))
    theta_d, z2 = np.array([1.0, 1.4]), np.zeros(2)

    def f(t, x):
        out = sliding_mode_torque(book, x[:6], x[6:], theta_d, z2, z2, gains)
        return dynamics(t, x, out.tau + 0.3 * np.cos(t), book)

    dt, x = 1e-3, np.zeros(12)
    s_hist = []
    for k in range(3000):
        s_hist.append(sliding_mode_torque(book, x[:6], x[6:], theta_d, z2, z2, gains).s)
        x = rk4_step(f, k * dt, x, dt)
    s = np.array(s_hist)
    s_dot = np.gradient(s, dt, axis=0)
    away = np.abs(s) > 0.05
    assert away[:100].all()  # it starts far from the surface
    margin = (s * s_dot + gains.eta * np.abs(s))[away]
    assert margin.max() <= 1e-3
    assert np.all(np.abs(s[-500:]) < 0.05)  # reached (|s0| / η = 1.4 s) and stays near s = 0


def test_boundary_layer_tracks_on_the_deluca_arm(deluca):
    """Continuous-time control with the exact model: s → 0, then e → 0 at rate Λ.
    (Sampled and held at 1 kHz, joint 2 stalls with s = 0.24: g⁻¹ = S amplifies the hold
    error as in inverse dynamics; see the README's findings.)"""
    gains = SlidingModeGains(
        np.array([3.0, 3.0]), np.array([1.0, 1.0]), np.zeros(2), boundary="sat", phi=0.05
    )
    theta_d, z2 = np.array([0.2, 0.3]), np.zeros(2)

    def f(t, x):
        return dynamics(t, x, sliding_mode_torque(deluca, x[:6], x[6:], theta_d, z2, z2, gains).tau, deluca)

    x = np.zeros(12)
    for k in range(4000):
        x = rk4_step(f, k * 1e-3, x, 1e-3)
    np.testing.assert_allclose(x[:2], theta_d, atol=1e-4)
    assert np.abs(sliding_mode_torque(deluca, x[:6], x[6:], theta_d, z2, z2, gains).s).max() < 1e-6


@pytest.mark.parametrize(
    "kw",
    [{"lam": [1.0]}, {"eta": [0.0, 1.0]}, {"delta_f": [-1.0, 0.0]}, {"boundary": "soft"}, {"phi": 0.0}],
)
def test_invalid_gains_are_rejected(kw):
    args = {"lam": [1.0, 1.0], "eta": [1.0, 1.0], "delta_f": [0.0, 0.0]} | kw
    arrays = {k: np.array(v) if isinstance(v, list) else v for k, v in args.items()}
    with pytest.raises(ValueError, match=r"gains|boundary|phi|equal length"):
        SlidingModeGains(**arrays)


@pytest.mark.parametrize("preset", ["deluca", "book"])
@pytest.mark.parametrize("boundary", ["sign", "tanh"])
def test_a_batch_of_arms_gets_each_arms_own_torque(preset, boundary, request):
    """The law on q, q̇ of shape (N, B) equals B separate calls (the Monte Carlo path)."""
    model = request.getfixturevalue(preset)
    rng = np.random.default_rng(51)
    B = 5
    q = np.concatenate([rng.normal(scale=0.5, size=(2, B)), rng.normal(scale=0.01, size=(4, B))])
    qd = rng.normal(scale=0.2, size=(6, B))
    gains = SlidingModeGains(np.array([3.0, 2.0]), np.array([1.0, 0.5]), np.array([0.2, 0.1]), boundary, 0.05)
    ref = (np.array([0.2, 0.3]), np.array([0.1, 0.0]), np.array([0.0, -0.1]))
    batch = sliding_mode_torque(model, q, qd, *ref, gains)
    assert batch.tau.shape == (2, B)
    assert batch.g.shape == ((2, 2) if preset == "book" else (2, 2, B))  # the book's M is constant
    for b in range(B):
        one = sliding_mode_torque(model, q[:, b], qd[:, b], *ref, gains)
        np.testing.assert_allclose(batch.tau[:, b], one.tau, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(batch.f_hat[:, b], one.f_hat, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(batch.g if preset == "book" else batch.g[..., b], one.g, rtol=1e-10)
