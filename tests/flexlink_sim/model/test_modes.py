"""Euler–Bernoulli mode shapes against analytic results."""

import numpy as np
import pytest

from flexlink_sim.model.modes import ModeShapeError, clamped_mass_modes, frequency_determinant, gauss_legendre

# Roots of 1 + cos λ cosh λ = 0 (Blevins, Formulas for Natural Frequency and Mode Shape).
CLAMPED_FREE_BETA_L = [1.8751, 4.6941, 7.8548]


def test_clamped_free_eigenvalues_match_analytic_roots():
    modes = clamped_mass_modes(0.45, 3)
    np.testing.assert_allclose(modes.lambdas, CLAMPED_FREE_BETA_L, rtol=1e-3)
    # and the determinant is the textbook frequency function up to a positive factor
    for lam in (1.0, 3.0, 6.0, 9.0):
        assert np.sign(frequency_determinant(lam)) == np.sign(1.0 + np.cos(lam) * np.cosh(lam))


def test_the_roots_are_the_clamped_free_roots_to_the_last_bits():
    """1 + cos λ cosh λ = 0 solved to 16 digits (the determinant's own roots: a
    bisection to the last bit, not a tolerance)."""
    lam = clamped_mass_modes(1.0, 3).lambdas
    exact = [1.8751040687119611, 4.6940911329741746, 7.8547574382376126]
    np.testing.assert_allclose(lam, exact, rtol=4e-16)


@pytest.mark.parametrize(("mu", "iota"), [(0.0, 0.0), (0.1, 0.01), (2.0, 0.3), (12.0, 5.35), (100.0, 0.0)])
def test_the_roots_are_scipys_brentq_roots(mu, iota):
    """The eigenvalues are those scipy's brentq finds in the same sign changes (the
    solver the model used before, kept here as the reference)."""
    from scipy.optimize import brentq

    lam = clamped_mass_modes(1.0, 6, mu, iota).lambdas
    grid = np.arange(1, 2000) * 1e-2  # the model's scan: λ from 0.01 in steps of 0.01
    f = np.array([frequency_determinant(g, mu, iota) for g in grid])
    changes = np.flatnonzero(f[:-1] * f[1:] < 0)[:6]
    ref = [
        brentq(frequency_determinant, grid[k], grid[k + 1], args=(mu, iota), xtol=1e-14, rtol=1e-15)
        for k in changes
    ]
    np.testing.assert_allclose(lam, ref, rtol=1e-14)


def test_high_clamped_free_modes_approach_asymptote():
    lam = clamped_mass_modes(1.0, 12).lambdas
    np.testing.assert_allclose(lam[5:], (2 * np.arange(6, 13) - 1) * np.pi / 2, rtol=1e-6)


def test_clamped_free_normalisation_and_orthogonality():
    L = 0.7
    modes = clamped_mass_modes(L, 4)
    x, w = gauss_legendre(80, L)
    phi = modes.evaluate(x)
    np.testing.assert_allclose((phi.T * w) @ phi, L * np.eye(4), atol=1e-12)
    np.testing.assert_allclose(np.abs(modes.at(L)), 2.0, rtol=1e-10)  # classical |φ(L)| = 2
    assert np.all(modes.at(L) > 0.0)
    # ∫₀ᴸ x φ_k dx = 2 L² / λ_k² for the classical form, whose tip value is 2(−1)^(k+1);
    # ours has φ(L) > 0, hence the alternating sign.
    signs = (-1.0) ** np.arange(4)
    np.testing.assert_allclose((x * w) @ phi, signs * 2 * L**2 / modes.lambdas**2, rtol=1e-10)


def test_tip_mass_ratio_one_matches_tabulated_root():
    # μ = m_t/(ρL) = 1, no rotary inertia: λ₁ = 1.24792 (Blevins, Table 8-8)
    assert clamped_mass_modes(1.0, 1, 1.0).lambdas[0] == pytest.approx(1.24792, rel=1e-4)


@pytest.mark.parametrize(("mu", "iota"), [(0.0, 0.0), (1.0, 0.0), (12.0, 5.35), (0.3, 0.02), (100.0, 0.0)])
def test_clamped_mass_eigenfunctions_satisfy_boundary_conditions(mu, iota):
    modes = clamped_mass_modes(0.5, 3, mu, iota)
    assert np.abs(modes.boundary_residuals()).max() < 1e-10


@pytest.mark.parametrize(("mu", "iota"), [(1.0, 0.0), (12.0, 5.35), (0.3, 0.02)])
def test_clamped_mass_modes_are_orthogonal_with_tip_load(mu, iota):
    """∫ρφᵢφⱼ + m φᵢφⱼ(L) + J φᵢ'φⱼ'(L) = ρL δᵢⱼ only if the tip conditions are right,
    and EI ∫φᵢ''φⱼ'' = ω² ρL δᵢⱼ (integration by parts with those conditions)."""
    L, rho, EI = 0.5, 0.2, 1.0
    modes = clamped_mass_modes(L, 3, mu, iota)
    x, w = gauss_legendre(100, L)
    phi, d2 = modes.evaluate(x), modes.evaluate(x, 2)
    tip, slope = modes.at(L), modes.at(L, 1)
    m_t, J_t = mu * rho * L, iota * rho * L**3
    mass = rho * (phi.T * w) @ phi + m_t * np.outer(tip, tip) + J_t * np.outer(slope, slope)
    np.testing.assert_allclose(mass, rho * L * np.eye(3), atol=1e-12)
    omega = modes.frequencies_rad_s(rho, EI)
    np.testing.assert_allclose(EI * (d2.T * w) @ d2, np.diag(omega**2 * rho * L), rtol=1e-9, atol=1e-9)


def test_large_tip_mass_lowers_first_frequency_like_a_spring_mass():
    # For μ → ∞ the first mode is a massless cantilever spring k = 3EI/L³ with the tip mass:
    # λ₁⁴ → 3/μ.
    mu = 1e3
    lam = clamped_mass_modes(1.0, 1, mu).lambdas[0]
    assert lam**4 == pytest.approx(3.0 / (mu + 0.2357), rel=1e-3)  # Rayleigh: 33/140 of the beam mass


def test_derivatives_match_finite_differences():
    modes = clamped_mass_modes(0.5, 3, 1.0, 0.05)
    x = np.linspace(0.05, 0.45, 7)
    h = 1e-6
    for d in range(3):
        fd = (modes.evaluate(x + h, d) - modes.evaluate(x - h, d)) / (2 * h)
        np.testing.assert_allclose(modes.evaluate(x, d + 1), fd, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"length": 0.0, "n_modes": 2},
        {"length": float("nan"), "n_modes": 2},
        {"length": 1.0, "n_modes": 0},
        {"length": 1.0, "n_modes": 2, "tip_mass_ratio": -1.0},
        {"length": 1.0, "n_modes": 2, "tip_inertia_ratio": float("inf")},
    ],
)
def test_invalid_arguments_are_rejected(kwargs):
    with pytest.raises(ModeShapeError):
        clamped_mass_modes(**kwargs)
