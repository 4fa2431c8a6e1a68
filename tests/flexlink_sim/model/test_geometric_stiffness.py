"""The geometric (centrifugal) stiffness of the assumed-modes model, validated against the
rotating-beam equation and against an exact foreshortened kinetic energy, not against
the model's own code."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad_vec, solve_ivp
from scipy.optimize import brentq

from flexlink_sim.model.dynamics import AssumedModesModel, build_model
from flexlink_sim.model.modal import locked_joint_modes
from flexlink_sim.model.params import PresetError, load_preset, params_from_mapping, preset_mapping
from flexlink_sim.simulation.population import ArmPopulation


def arm(preset: str, geometric: bool, modes: int | None = None, **changes) -> AssumedModesModel:
    p = load_preset(preset)
    links = tuple(
        dataclasses.replace(link, damping_ratio=0.0, n_modes=modes or link.n_modes) for link in p.links
    )
    model = build_model(dataclasses.replace(p, links=links, geometric_stiffness=geometric, **changes))
    assert isinstance(model, AssumedModesModel)
    return model


# -- the reference: the modal ODE of a uniform cantilever spinning about its root ------------
def rotating_beam_residual(omega_bar: float, spin_bar: float, in_plane: bool) -> float:
    """Tip boundary residual of EI w'''' − (N w')' − ρΩ² w [in plane] = ρω² w,
    N(x) = ρΩ²(L² − x²)/2, clamped at x = 0, free at L (N(L) = 0), in ξ = x/L with
    ω̄ = ω √(ρL⁴/EI), Ω̄ likewise. Shooting from the two clamped-root solutions."""
    nu, lam = spin_bar**2, omega_bar**2 + (spin_bar**2 if in_plane else 0.0)

    def rhs(x: float, y: np.ndarray) -> list[float]:
        tension, slope = 0.5 * nu * (1.0 - x * x), -nu * x
        return [y[1], y[2], y[3], slope * y[1] + tension * y[2] + lam * y[0]]

    tips = [
        solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[2:, -1]
        for y0 in ([0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    ]
    return float(np.linalg.det(np.array(tips).T))


def rotating_beam_frequencies(spin_bar: float, count: int = 2, in_plane: bool = True) -> np.ndarray:
    """The first ``count`` ω̄ of the spinning cantilever (brackets on a grid, then Brent)."""
    grid = np.linspace(0.5, 40.0, 400)
    values = [rotating_beam_residual(w, spin_bar, in_plane) for w in grid]
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if fa * fb < 0.0:
            roots.append(brentq(rotating_beam_residual, a, b, args=(spin_bar, in_plane), xtol=1e-13))
            if len(roots) == count:
                break
    return np.array(roots)


def locked_frequencies_bar(model: AssumedModesModel, spin_bar: float, length: float) -> np.ndarray:
    link = model.params.links[0]
    scale = np.sqrt(link.flexural_rigidity / (link.density * length**4))
    result = locked_joint_modes(model, spin_rate=spin_bar * scale)
    return 2 * np.pi * np.array(result.frequencies_hz) / scale


def test_the_reference_reproduces_the_published_flapwise_frequencies():
    """Wright et al. (1982), Hodges & Rutkowski (1981): a uniform cantilever spinning about
    its root, out of plane, ω̄₁ = 3.6816, 4.1373, 6.4495 and ω̄₂ = 22.1810, 22.6149, 25.4461
    at Ω̄ = 1, 2, 5 (3.5160 and 22.0345 at rest)."""
    published = {0: (3.5160, 22.0345), 1: (3.6816, 22.1810), 2: (4.1373, 22.6149), 5: (6.4495, 25.4461)}
    for spin, want in published.items():
        np.testing.assert_allclose(rotating_beam_frequencies(spin, in_plane=False), want, atol=1.5e-4)


@pytest.mark.parametrize("spin_bar", [1.0, 2.0, 5.0])
def test_a_spinning_link_has_the_frequencies_of_the_rotating_beam_equation(spin_bar):
    """single, four modes, in the plane of rotation: the Ritz frequencies lie above the
    exact ones (a Ritz bound) and within 3e-4 of them; without the option the model is far
    off (it softens)."""
    L = load_preset("single").links[0].length
    exact = rotating_beam_frequencies(spin_bar)
    got = locked_frequencies_bar(arm("single", True, modes=4), spin_bar, L)[:2]
    assert np.all(got >= exact * (1 - 1e-9))
    np.testing.assert_allclose(got, exact, rtol=3e-4)
    if spin_bar < 3.5160:  # the linear model: ω̄₁² = 3.5160² − Ω̄², at least 4 % low here
        linear = locked_frequencies_bar(arm("single", False, modes=4), spin_bar, L)[0]
        assert linear < 0.96 * exact[0]
    else:  # … and beyond Ω̄ = ω̄₁ it diverges
        link = load_preset("single").links[0]
        spin = spin_bar * np.sqrt(link.flexural_rigidity / (link.density * L**4))
        assert not locked_joint_modes(arm("single", False, modes=4), spin_rate=spin).stable


@pytest.mark.parametrize("spin_bar", [0.0, 1.0, 2.0, 5.0])
def test_two_locked_links_are_one_spinning_beam_of_twice_the_length(spin_bar):
    """Two equal links, no hubs beyond the first or payload, joint 2 locked: one uniform
    cantilever of length 2L. This exercises the axial load link 2 puts on link 1 and the
    terms between the two links' frames (four modes per link: within 1e-4)."""
    model = arm(
        "deluca",
        True,
        modes=4,
        hub_mass=(0.0, 0.0),
        hub_inertia=(0.1, 0.0),
        payload_mass=0.0,
        payload_inertia=0.0,
    )
    L = sum(link.length for link in model.params.links)
    got = locked_frequencies_bar(model, spin_bar, L)[:2]
    np.testing.assert_allclose(got, rotating_beam_frequencies(spin_bar), rtol=1e-4)


@pytest.mark.parametrize("spin", [1.0, 3.0, 5.0])
def test_without_the_option_the_spin_softens_as_the_linear_model_predicts(spin):
    """The linear-deformation model of a clamped-free link: the centrifugal force of the
    transverse deflection alone, ω_k² = ω_k0² − Ω² exactly, for every mode."""
    model = arm("single", False)
    rest = np.array(locked_joint_modes(model).frequencies_hz) * 2 * np.pi
    spun = np.array(locked_joint_modes(model, spin_rate=spin).frequencies_hz) * 2 * np.pi
    np.testing.assert_allclose(spun**2, rest**2 - spin**2, rtol=1e-9)


# -- M is the second-order part of the exact foreshortened kinetic energy ----------------------
def slope_integrals(model: AssumedModesModel, link: int, x: float) -> np.ndarray:
    """∫₀ˣ φ′φ′ᵀ by adaptive quadrature (not the model's Gauss rule)."""
    shape = model.shapes[link]
    value, _ = quad_vec(
        lambda s: np.outer(shape.at(s, 1), shape.at(s, 1)), 0.0, x, epsabs=1e-15, epsrel=1e-13
    )
    return np.asarray(value)


def foreshortened_mass_matrix(model: AssumedModesModel, q: np.ndarray, grams) -> np.ndarray:
    """Σ m_p J_pᵀ J_p with the exact positions p = r_i + R(α_i)[x − ½vᵀS(x)v, φ(x)·v] of
    the model's mass points (J by complex step, exact to rounding)."""
    n, N = model.n_links, model.n_coordinates
    kin = model.kinematics
    points, weights = model._points, model._weights

    def positions(qc: np.ndarray) -> list[np.ndarray]:
        out, r, alpha = [], np.zeros(2, dtype=complex), 0.0 + 0.0j
        for i in range(n):
            v = qc[kin.v_slices[i]]
            alpha = alpha + qc[i] + (kin.tip_slope[i - 1] @ qc[kin.v_slices[i - 1]] if i > 0 else 0.0)
            c, s = np.cos(alpha), np.sin(alpha)
            ax = points.x[i] - 0.5 * np.einsum("pkl,k,l->p", grams[i], v, v)
            tr = points.phi[i] @ v
            p = r[None, :] + np.stack([c * ax - s * tr, s * ax + c * tr], axis=1)
            out.append(p)
            r = p[-1]
        return out

    h = 1e-30
    columns = [[np.imag(p) / h for p in positions(q + 1j * h * e)] for e in np.eye(N)]
    M = model._rotary_inertia.copy()
    for i in range(n):
        J = np.stack([columns[k][i] for k in range(N)], axis=2)  # (P, 2, N)
        M += np.einsum("p,pxn,pxk->nk", weights[i], J, J)
    return M


def test_the_mass_matrix_is_the_second_order_part_of_the_foreshortened_kinetic_energy():
    """Along v = ε v₀ the model's M differs from the exact foreshortened one by O(ε³) (the
    consistent second-order truncation: the error falls 8× per halving of ε), while the
    linear-deformation M differs by O(ε) (2×): the option adds exactly the missing first-
    and second-order terms."""
    model = arm("deluca", True)
    off = arm("deluca", False)
    n = model.n_links
    grams = [np.array([slope_integrals(model, i, x) for x in model._points.x[i]]) for i in range(n)]
    rng = np.random.default_rng(3)
    for _ in range(2):
        theta, v0 = rng.uniform(-2, 2, n), rng.normal(scale=0.2, size=model.n_coordinates - n)
        errors, errors_off = [], []
        for e in (0.4, 0.2, 0.1, 0.05):
            q = np.concatenate([theta, e * v0])
            exact = foreshortened_mass_matrix(model, q, grams)
            errors.append(np.abs(model.mass_matrix(q) - exact).max())
            errors_off.append(np.abs(off.mass_matrix(q) - exact).max())
        ratios = np.array(errors[:-1]) / np.array(errors[1:])
        ratios_off = np.array(errors_off[:-1]) / np.array(errors_off[1:])
        assert np.all((ratios > 7.0) & (ratios < 9.0)), (errors, ratios)
        assert np.all((ratios_off > 1.8) & (ratios_off < 2.2)), (errors_off, ratios_off)
        assert errors[-1] < 1e-3 * errors_off[-1]


def test_a_payload_variation_with_the_option_equals_an_arm_built_with_that_payload():
    """single (clamped-free shapes, which do not depend on the payload): the population's
    affine payload expansion carries the payload's axial load too."""
    masses = np.array([0.0, 0.05, 0.2])
    nominal = arm("single", True)
    pop = ArmPopulation(nominal, masses.size, payload_mass=masses, compiled=False)
    rng = np.random.default_rng(6)
    x = np.concatenate(
        [rng.normal(scale=0.5, size=(1, 3)), rng.normal(scale=0.005, size=(2, 3)), rng.normal(size=(3, 3))]
    )
    got = pop.dynamics(0.0, x, np.zeros((1, 3)))
    for b, m in enumerate(masses):
        built = arm("single", True, payload_mass=float(m))
        q, qd = x[:3, b], x[3:, b]
        M, h = built.mass_matrix_and_bias(q, qd)
        want = np.linalg.solve(M, -h - built.stiffness @ q)
        np.testing.assert_allclose(got[3:, b], want, rtol=1e-10, atol=1e-12)


def test_the_option_is_read_from_a_robot_file_and_refused_where_it_does_not_apply():
    values, source = preset_mapping("deluca")
    assert params_from_mapping(values, source).geometric_stiffness is False
    assert params_from_mapping({**values, "geometric_stiffness": True}, source).geometric_stiffness
    assert load_preset("single").geometric_stiffness is True
    with pytest.raises(PresetError, match=r"geometric_stiffness.*true or false"):
        params_from_mapping({**values, "geometric_stiffness": "yes"}, source)
    with pytest.raises(PresetError, match=r"geometric_stiffness.*gravity"):
        params_from_mapping({**values, "geometric_stiffness": True, "gravity": 9.81}, source)
    book, book_source = preset_mapping("book")
    with pytest.raises(PresetError, match=r"geometric_stiffness.*assumed_modes"):
        params_from_mapping({**book, "geometric_stiffness": True}, book_source)


def test_the_shipped_stiffened_deluca_is_the_preset_with_the_option_on():
    path = Path(__file__).resolve().parents[3] / "experiments" / "robots" / "deluca_geometric.yaml"
    stiffened, base = load_preset(path), load_preset("deluca")
    assert stiffened.geometric_stiffness is True
    same = dataclasses.replace(
        stiffened, geometric_stiffness=False, name=base.name, description=base.description
    )
    assert same == base


def first_locked_hz(preset: str, modes: int, spin: float) -> float:
    p = load_preset(preset)
    p = dataclasses.replace(p, links=tuple(dataclasses.replace(link, n_modes=modes) for link in p.links))
    model = build_model(p)
    return float(locked_joint_modes(model, np.zeros(model.n_links), spin).frequencies_hz[0])


def test_the_presets_two_modes_are_converged_at_rest_but_not_in_a_spin():
    """docs/model_validity.md's convergence table: every mode added lowers the spinning
    arm's first frequency (a Ritz bound). The presets' 2 modes per link leave single at
    30 rad/s 3.0e-3 above the rotating-beam equation and deluca_geometric at 5 rad/s 0.74 %
    above its 10-mode value; at rest deluca's 2 modes are within 1e-6 of 10."""
    single = load_preset("single")
    link = single.links[0]
    scale = np.sqrt(link.flexural_rigidity / (link.density * link.length**4))
    exact = rotating_beam_frequencies(30.0 / scale)[0] * scale / (2 * np.pi)
    errors = np.array([first_locked_hz("single", k, 30.0) / exact - 1 for k in range(1, 7)])
    assert np.all(errors > 0), errors
    assert np.all(np.diff(errors) < 0), errors
    assert errors[1] == pytest.approx(3.0e-3, rel=0.02)
    assert errors[5] < 3e-5
    geometric = str(Path(__file__).resolve().parents[3] / "experiments" / "robots" / "deluca_geometric.yaml")
    spun = np.array([first_locked_hz(geometric, k, 5.0) for k in (1, 2, 3, 4, 5, 6, 10)])
    assert np.all(np.diff(spun) < 0), spun
    assert spun[1] / spun[-1] - 1 == pytest.approx(7.4e-3, rel=0.02)
    assert spun[-1] == pytest.approx(0.5186, abs=1e-4)  # an independent finite-element check
    rest = [first_locked_hz("deluca", k, 0.0) for k in (2, 10)]
    assert abs(rest[0] / rest[1] - 1) < 1e-6
