"""Modes of the assembled arm (flexlink_sim.model.modal) against closed forms and an independent
evaluation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.modal import free_joint_modes, locked_joint_modes
from flexlink_sim.model.params import load_preset

#: clamped-free Euler–Bernoulli eigenvalues βL of the first two modes
CLAMPED_FREE = (1.8751040687, 4.6940911330)


def single(modes: int = 2, damping: float | None = None):
    p = load_preset("single")
    links = tuple(
        dataclasses.replace(
            link, n_modes=modes, damping_ratio=link.damping_ratio if damping is None else damping
        )
        for link in p.links
    )
    return build_model(dataclasses.replace(p, links=links))


def test_a_locked_link_has_the_euler_bernoulli_frequencies_and_the_presets_damping():
    model = single()
    link = model.params.links[0]
    scale = np.sqrt(link.flexural_rigidity / (link.density * link.length**4))
    want = np.array(CLAMPED_FREE) ** 2 * scale / (2 * np.pi)
    result = locked_joint_modes(model)
    np.testing.assert_allclose(result.frequencies_hz, want, rtol=1e-9)
    # clamped-free shapes with no tip load: D = 2ζωρL is modal, each mode gets ζ
    np.testing.assert_allclose(result.damping_ratios, link.damping_ratio, rtol=1e-9)
    assert result.stable
    assert result.joints == "locked"


def hub_beam_residual(omega: float, hub: float, rho: float, ei: float, length: float) -> float:
    """Tip residual of a uniform beam on a free hub of inertia J: Y'''' = (ρω²/EI) Y with
    Y(0) = 0, EI Y''(0) = −J ω² Y'(0) (the root moment turns the hub), Y''(L) = Y'''(L) = 0."""
    k4 = rho * omega**2 / ei

    def rhs(x: float, y: np.ndarray) -> list[float]:
        return [y[1], y[2], y[3], k4 * y[0]]

    starts = ([0.0, 1.0, -hub * omega**2 / ei, 0.0], [0.0, 0.0, 0.0, 1.0])
    tips = [
        solve_ivp(rhs, (0, length), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[2:, -1] for y0 in starts
    ]
    return float(np.linalg.det(np.array(tips).T))


def test_a_free_link_has_the_frequencies_of_a_beam_on_a_free_hub():
    """single, joint free: the pinned beam with the hub's rotary inertia at its root (the
    shooting solution of the beam equation); six modes: within 1e-5."""
    model = single(modes=6, damping=0.0)
    link, hub = model.params.links[0], model.params.hub_inertia[0]
    args = (hub, link.density, link.flexural_rigidity, link.length)
    grid = np.linspace(5.0, 200.0, 400)
    values = [hub_beam_residual(w, *args) for w in grid]
    exact = [
        brentq(hub_beam_residual, a, b, args=args, xtol=1e-12) / (2 * np.pi)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True)
        if fa * fb < 0
    ][:2]
    result = free_joint_modes(model)
    np.testing.assert_allclose(result.frequencies_hz[:2], exact, rtol=1e-5)
    np.testing.assert_allclose(result.damping_ratios, 0.0, atol=1e-9)


def test_deluca_agrees_with_an_independent_evaluation_and_its_damping_is_not_the_presets():
    """The values of the independent check of the model: locked 0.438, 1.973,
    2.669, 16.12 Hz; free 1.42, 2.65, 16.12, 29.29 Hz. The links' ζ = 1 % gives the
    assembled arm 0.90–1.29 % with the joints locked."""
    model = build_model(load_preset("deluca"))
    locked, free = locked_joint_modes(model), free_joint_modes(model)
    np.testing.assert_allclose(locked.frequencies_hz, [0.438, 1.973, 2.669, 16.12], rtol=2e-3)
    np.testing.assert_allclose(free.frequencies_hz, [1.42, 2.65, 16.12, 29.29], rtol=2e-3)
    assert min(locked.damping_ratios) == pytest.approx(0.0090, abs=1e-4)
    assert max(locked.damping_ratios) == pytest.approx(0.0129, abs=1e-4)


def test_the_linear_model_diverges_between_4_0_and_4_4_rad_s_and_the_stiffened_one_does_not():
    """Spin softening of the linear-deformation model: the first locked-joint frequency
    falls with Ω (0.392 Hz at 2 rad/s, 0.320 at 3), and between 4.0 and 4.4 rad/s a real
    eigenvalue turns positive (+0.85/s undamped at 4.4); with the geometric stiffness the
    frequency rises instead."""
    params = load_preset("deluca")
    undamped = dataclasses.replace(
        params, links=tuple(dataclasses.replace(link, damping_ratio=0.0) for link in params.links)
    )
    linear, stiff = (
        build_model(undamped),
        build_model(dataclasses.replace(undamped, geometric_stiffness=True)),
    )
    f = [locked_joint_modes(linear, spin_rate=w).frequencies_hz[0] for w in (0.0, 2.0, 3.0)]
    np.testing.assert_allclose(f, [0.438, 0.392, 0.320], atol=1e-3)
    assert locked_joint_modes(linear, spin_rate=4.0).stable
    diverging = locked_joint_modes(linear, spin_rate=4.4)
    assert diverging.unstable_growth_rates[0] == pytest.approx(0.85, abs=0.01)
    rising = [locked_joint_modes(stiff, spin_rate=w).frequencies_hz[0] for w in (0.0, 2.0, 4.4, 5.0)]
    assert np.all(np.diff(rising) > 0.0)


def test_a_bent_spinning_arm_is_linearised_about_its_steady_deflection():
    model = build_model(load_preset("deluca"))
    result = locked_joint_modes(model, np.array([0.3, 1.2]), spin_rate=3.0)
    v = np.array(result.static_deflection)
    n = model.n_links
    q = np.concatenate([[0.3, 1.2], v])
    qd = np.zeros(model.n_coordinates)
    qd[0] = 3.0
    _, h = model.mass_matrix_and_bias(q, qd)
    np.testing.assert_allclose((h + model.stiffness @ q)[n:], 0.0, atol=1e-10)
    assert np.abs(v).max() > 1e-3  # the centrifugal load does bend a bent arm


@pytest.mark.parametrize("theta", [[0.0], [np.nan, 0.0], [0.0, np.inf]])
def test_bad_joint_angles_are_refused(theta):
    with pytest.raises(ValueError, match="joint angles"):
        locked_joint_modes(build_model(load_preset("deluca")), np.array(theta))


def test_the_static_deflection_balances_gravity_on_the_modal_rows():
    """A vertical deluca at rest at θ = (0.3, −0.2): G + K q vanishes on the modal rows
    at v*, the deflection free_joint_modes linearises about; without gravity v* = 0."""
    from flexlink_sim.model.modal import static_deflection

    p = dataclasses.replace(load_preset("deluca"), gravity=9.81)
    model = build_model(p)
    theta = np.array([0.3, -0.2])
    v = static_deflection(model, theta)
    q = np.concatenate([theta, v])
    assert np.abs(v).max() > 1e-4  # gravity bends it
    np.testing.assert_allclose((model.gravity(q) + model.stiffness @ q)[2:], 0.0, atol=1e-10)
    np.testing.assert_allclose(v, free_joint_modes(model, theta).static_deflection, rtol=1e-12)
    np.testing.assert_array_equal(static_deflection(build_model(load_preset("deluca")), theta), np.zeros(4))
