"""Dynamics (5.4, 5.42, 5.60) validated against analytics, not against itself."""

import dataclasses
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexlink_sim.compiled.dynamics import CompiledDynamics
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import NonPhysicalModelWarning, build_model, dynamics
from flexlink_sim.model.integrators import integrate_rk4, rk4_step
from flexlink_sim.model.params import load_preset

from ...conftest import within_range


def random_state(model, rng, deflection=0.02):
    n, N = model.n_links, model.n_coordinates
    q = np.concatenate([rng.uniform(-np.pi, np.pi, n), rng.normal(scale=deflection, size=N - n)])
    return q, rng.normal(size=N)


def undamped(name, gravity=0.0, geometric=False):
    p = load_preset(name)
    links = tuple(dataclasses.replace(link, damping_ratio=0.0) for link in p.links)
    return build_model(dataclasses.replace(p, links=links, gravity=gravity, geometric_stiffness=geometric))


def mass_matrix_derivatives(model, q, h=1e-6):
    """dM[k] = ∂M/∂q_k by central differences (independent of the model's Coriolis code)."""
    return np.array(
        [(model.mass_matrix(q + h * e) - model.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    )


def christoffel_matrix(dM, qd):
    """C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k."""
    return 0.5 * (
        np.einsum("kij,k->ij", dM, qd) + np.einsum("jik,k->ij", dM, qd) - np.einsum("ijk,k->ij", dM, qd)
    )


def test_mass_matrix_symmetric_positive_definite(physical_model):
    """With the geometric stiffness the states are drawn with tip slopes up to 0.5 rad
    (:func:`within_range`: single's second mode at v = 0.05 is already ~1.1 rad)."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, _ = random_state(physical_model, rng, deflection=0.05)
        M = physical_model.mass_matrix(within_range(physical_model, q))
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M)[0] > 0.0


def test_rigid_block_matches_two_link_closed_form(deluca):
    """At v = 0 the joint block of M is the rigid two-link arm's inertia."""
    rho, L1, L2 = 0.2, 0.5, 0.5
    Jh1 = Jh2 = 0.1
    mh2, mp, Jp = 1.0, 0.1, 0.0005
    m2 = rho * L2
    I2 = rho * L2**3 / 3 + mp * L2**2 + Jh2 + Jp  # about joint 2
    s2 = m2 * L2 / 2 + mp * L2  # first moment of link 2 + payload about joint 2
    for t2 in (0.0, 0.8, -2.1):
        q = np.zeros(6)
        q[1] = t2
        M = deluca.mass_matrix(q)
        m11 = Jh1 + rho * L1**3 / 3 + (mh2 + m2 + mp) * L1**2 + I2 + 2 * L1 * s2 * np.cos(t2)
        m12 = I2 + L1 * s2 * np.cos(t2)
        np.testing.assert_allclose(M[:2, :2], [[m11, m12], [m12, I2]], rtol=1e-13)


def test_single_link_modal_block_matches_cantilever_integrals():
    """Clamped-free link, no tip load: M_vv = ρL I, M_θv = ρ ∫ x φ = ρ 2L²/λ² (±)."""
    model = build_model(load_preset("single"))
    rho, L, Jh = 0.155, 0.419, 0.00208
    M = model.mass_matrix(np.zeros(3))
    lam = model.shapes[0].lambdas
    np.testing.assert_allclose(M[1:, 1:], rho * L * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(M[0, 1:], rho * 2 * L**2 / lam**2 * np.array([1, -1]), rtol=1e-12)
    assert M[0, 0] == pytest.approx(Jh + rho * L**3 / 3, rel=1e-14)


def test_coriolis_equals_christoffel_form_and_skew_symmetry(physical_model):
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, qd = random_state(physical_model, rng)
        dM = mass_matrix_derivatives(physical_model, q)
        C = christoffel_matrix(dM, qd)
        F = physical_model.coriolis(q, qd)
        np.testing.assert_allclose(C @ qd, F, atol=1e-9 * max(1.0, np.abs(F).max()))
        S = np.einsum("kij,k->ij", dM, qd) - 2 * C
        np.testing.assert_allclose(S, -S.T, atol=1e-9)


def test_gravity_is_the_gradient_of_the_potential():
    model = undamped("deluca", gravity=9.81)
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(5):
        q, _ = random_state(model, rng)
        grad = [
            (model.potential_energy(q + h * e) - model.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(6)
        ]
        np.testing.assert_allclose(model.gravity(q) + model.stiffness @ q, grad, rtol=1e-7, atol=1e-8)


def energy_drift(model, x0, dt, duration, every=20):
    """The largest |E(t) − E(0)| / E(0), checked every ``every`` RK4 steps of ``dt``.

    The steps are the compiled kernel's (:class:`CompiledDynamics`: 100 000 steps in
    ~0.1 s where numpy takes ~30 s); its step equals :func:`rk4_step` over
    :func:`dynamics` to 1e-12 (tests/flexlink_sim/compiled/test_dynamics.py), and
    :func:`test_energy_drift_of_the_numpy_form_matches_the_compiled_one` runs the numpy
    form itself over a shorter span."""
    compiled = CompiledDynamics(model, ("rk4",))
    n = model.n_links
    zeros, rows = np.zeros(n), np.zeros((4, n))
    E0 = model.energy(x0)
    x, worst = x0.copy(), 0.0
    for k in range(round(duration / dt) // every):
        x, ok = compiled.rk4(x, zeros, zeros, rows, k * every * dt, dt, every)
        assert ok
        worst = max(worst, abs(model.energy(x) - E0))
    return worst / E0


def numpy_energy_drift(model, x0, dt, duration, every=20):
    """:func:`energy_drift` stepped by the numpy reference, :func:`rk4_step` over :func:`dynamics`."""
    u = np.zeros(model.n_links)
    E0 = model.energy(x0)
    x, worst = x0.copy(), 0.0
    for k in range(round(duration / dt)):
        x = rk4_step(dynamics, k * dt, x, dt, u, model)
        if k % every == every - 1:
            worst = max(worst, abs(model.energy(x) - E0))
    return worst / E0


DELUCA_X0 = np.array([0.3, -0.5, 0.01, -0.002, 0.005, 0.001, 2.0, -3.0, 0.0, 0.05, -0.02, 0.1])


@pytest.mark.parametrize(
    ("gravity", "duration", "geometric"), [(0.0, 10.0, False), (9.81, 2.0, False), (0.0, 10.0, True)]
)
def test_energy_drift_shrinks_at_rk4_order(gravity, duration, geometric):
    """Damping and input off: drift → 0 at least as fast as dt⁴ (16× per halving; RK4's
    energy error on an oscillatory system is in fact O(dt⁵), ~32×). An inexact Coriolis
    or gravity term, or a geometric stiffness that is not the kinetic energy's, would
    leave a drift that does not shrink."""
    model = undamped("deluca", gravity, geometric)
    drifts = [energy_drift(model, DELUCA_X0, dt, duration) for dt in (1.6e-3, 8e-4, 4e-4)]
    ratios = np.array(drifts[:-1]) / np.array(drifts[1:])
    assert np.all(ratios > 14.0), (drifts, ratios)


@pytest.mark.parametrize("geometric", [False, True])
def test_energy_drift_below_1e_minus_6_at_0_1_ms_over_10_s(geometric):
    model = undamped("deluca", geometric=geometric)
    assert energy_drift(model, DELUCA_X0, 1e-4, 10.0) < 1e-6


@pytest.mark.parametrize("geometric", [False, True])
def test_energy_drift_of_the_numpy_form_matches_the_compiled_one(geometric):
    """The numpy reference conserves energy itself: over 0.5 s at 0.8 ms its drift is the
    compiled kernel's (the same arithmetic, to rounding), and it shrinks at RK4's order."""
    model = undamped("deluca", geometric=geometric)
    drifts = [numpy_energy_drift(model, DELUCA_X0, dt, 0.5) for dt in (1.6e-3, 8e-4)]
    assert drifts[0] / drifts[1] > 14.0, drifts
    np.testing.assert_allclose(drifts[1], energy_drift(model, DELUCA_X0, 8e-4, 0.5), rtol=1e-6)


def test_damping_dissipates_energy(deluca):
    u = np.zeros(2)
    x, dt = DELUCA_X0.copy(), 1e-3
    energies = [deluca.energy(x)]
    for k in range(2000):
        x = rk4_step(dynamics, k * dt, x, dt, u, deluca)
        energies.append(deluca.energy(x))
    assert np.all(np.diff(energies) <= 1e-12 * energies[0])
    assert energies[-1] < 0.999 * energies[0]


def test_book_reproduces_5_86_and_warns_about_its_inertia():
    with pytest.warns(NonPhysicalModelWarning, match=r"not positive definite.*-1\.849.*-0\.2599"):
        book = build_model(load_preset("book"))
    M = book.mass_matrix(np.zeros(6))
    expected = np.zeros((6, 6))
    expected[:2, :2] = [[1, 2], [2, 1]]
    expected[:2, 2:] = [[1, 1, 0.2, 0.3], [0.5, 0.1, 2, 0.7]]
    expected[2:, :2] = expected[:2, 2:].T
    expected[2:, 2:] = np.eye(4)
    np.testing.assert_array_equal(M, expected)
    np.testing.assert_array_equal(np.diag(book.damping), [0, 0, 0.04, 0.08, 0.03, 0.06])
    np.testing.assert_array_equal(np.diag(book.stiffness), [0, 0, 0.02, 0.04, 0.03, 0.06])
    rng = np.random.default_rng(1)
    q, qd = random_state(book, rng)
    np.testing.assert_array_equal(book.coriolis(q, qd), 0.0)
    np.testing.assert_array_equal(book.mass_matrix(q), M)  # constant
    assert len(book.warnings) == 1
    # (5.4) solved for the accelerations
    tau = np.array([0.3, -0.2])
    qdd = book.accelerations(q, qd, tau)
    np.testing.assert_allclose(
        M @ qdd + book.damping @ qd + book.stiffness @ q, np.r_[tau, 0, 0, 0, 0], atol=1e-12
    )


def test_presets_have_no_warning_when_physical(physical_model):
    assert physical_model.warnings == []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_model(physical_model.params)


def test_dynamics_works_with_solve_ivp_and_rk4_alike(deluca):
    u = np.array([0.05, -0.02])
    sol = solve_ivp(
        dynamics, (0.0, 1.0), DELUCA_X0, args=(u, deluca), method="DOP853", rtol=1e-11, atol=1e-12
    )
    # dt = 0.25 ms: ω dt = 0.025 on the 15.9 Hz mode, RK4 error ~1e-9 after 1 s
    _, xs = integrate_rk4(dynamics, DELUCA_X0, 0.0, 2.5e-4, 4000, u, deluca)
    np.testing.assert_allclose(xs[-1], sol.y[:, -1], atol=2e-8)


def test_contact_force_enters_as_minus_j_transpose(deluca):
    """(5.42): the tip force F on the surface acts on the robot as −Jᵀ F."""
    q = np.zeros(6)
    q[:2] = 0.2, 0.3
    qd = np.zeros(6)
    p = deluca.kinematics.tip_position(q)
    surface = ContactSurface(point=p - np.array([0.01, 0.0]), normal=np.array([1.0, 0.0]), stiffness=100.0)
    F = deluca.tip_force(q, qd, surface)
    np.testing.assert_allclose(F, [1.0, 0.0])  # 100 N/m × 0.01 m along η
    x = np.concatenate([q, qd])
    free = dynamics(0.0, x, np.zeros(2), deluca)
    pushed = dynamics(0.0, x, np.zeros(2), deluca, surface)
    J = deluca.kinematics.tip_jacobian(q)
    np.testing.assert_allclose(deluca.mass_matrix(q) @ (pushed[6:] - free[6:]), -J.T @ F, atol=1e-12)


def test_book_accelerations_solve_5_4_with_and_without_contact(book):
    """The constant-M fast path (M⁻¹ products formed once) is (5.4) solved for q̈."""
    rng = np.random.default_rng(31)
    q, qd, tau = rng.normal(size=6), rng.normal(size=6), rng.normal(size=2)
    rhs = book.input_matrix @ tau - book.damping @ qd - book.stiffness @ q
    np.testing.assert_allclose(
        book.accelerations(q, qd, tau), np.linalg.solve(book.mass_matrix(q), rhs), rtol=1e-12
    )
    force = np.array([0.3, -0.2])
    J = book.kinematics.tip_jacobian(q)
    expected = np.linalg.solve(book.mass_matrix(q), rhs - J.T @ force)
    np.testing.assert_allclose(book.accelerations(q, qd, tau, force), expected, rtol=1e-12)
