"""Kinematics (5.29–5.46): Jacobians, rigid limit, and the seed's first-order formulas."""

import numpy as np
import pytest


def random_configuration(model, rng, deflection=0.02):
    q = np.zeros(model.n_coordinates)
    q[: model.n_links] = rng.uniform(-np.pi, np.pi, model.n_links)
    q[model.n_links :] = rng.normal(scale=deflection, size=model.n_coordinates - model.n_links)
    return q


def test_jacobians_equal_finite_differences(any_model):
    kin = any_model.kinematics
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(10):
        q = random_configuration(any_model, rng)
        J = kin.tip_jacobian(q)
        fd = np.column_stack(
            [(kin.tip_position(q + h * e) - kin.tip_position(q - h * e)) / (2 * h) for e in np.eye(q.size)]
        )
        np.testing.assert_allclose(J, fd, atol=1e-8)
        J_theta, J_v = J[:, : any_model.n_links], J[:, any_model.n_links :]
        assert J_theta.shape == (2, any_model.n_links)
        assert J_v.shape == (2, any_model.n_coordinates - any_model.n_links)


def test_velocity_product_acceleration_is_the_second_derivative_along_a_path(deluca):
    """a0 = J̇ q̇: for q(t) = q0 + t q̇ (q̈ = 0), p̈(0) from finite differences."""
    kin = deluca.kinematics
    rng = np.random.default_rng(3)
    q, qd = random_configuration(deluca, rng), rng.normal(size=deluca.n_coordinates)
    h = 1e-4
    fd = (kin.tip_position(q + h * qd) - 2 * kin.tip_position(q) + kin.tip_position(q - h * qd)) / h**2
    _, _, accels = kin.evaluate(kin.tips, q, qd)
    np.testing.assert_allclose(accels[-1][-1], fd, rtol=1e-5, atol=1e-6)


def test_rigid_configuration_is_the_rigid_arm(deluca):
    kin = deluca.kinematics
    for t1, t2 in [(0.0, 0.0), (0.3, -1.2), (2.0, 0.7)]:
        q = np.zeros(6)
        q[:2] = t1, t2
        expected = 0.5 * np.array([np.cos(t1) + np.cos(t1 + t2), np.sin(t1) + np.sin(t1 + t2)])
        np.testing.assert_allclose(kin.tip_position(q), expected, atol=1e-15)


def seed_tip_position(kin, q):
    """(5.43)–(5.44) as printed: E₁ = [[1, −w'], [w', 1]] (first order in w')."""
    (L1, L2), (t1, t2) = kin.lengths, q[:2]
    v1, v2 = q[kin.v_slices[0]], q[kin.v_slices[1]]
    w1, w2 = kin.tip_phi[0] @ v1, kin.tip_phi[1] @ v2
    w1e = kin.tip_slope[0] @ v1
    c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t1 + t2), np.sin(t1 + t2)
    r2 = np.array([L1 * c1 - w1 * s1, L1 * s1 + w1 * c1])
    W2 = np.array([[c12 - w1e * s12, -s12 - w1e * c12], [s12 + w1e * c12, c12 - w1e * s12]])
    return r2 + W2 @ np.array([L2, w2]), w1e


@pytest.mark.parametrize("scale", [1e-2, 1e-3])
def test_agrees_with_seed_5_43_to_first_order_in_the_tip_slope(deluca, scale):
    """Ours uses the exact rotation by w'₁ₑ; the seed's E₁ is its linearisation, so the
    two differ by O(w'²) (cos w' ≈ 1 − w'²/2): at most L₂ w'²/2 + |w₂| w'²/2."""
    kin = deluca.kinematics
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = random_configuration(deluca, rng, deflection=scale)
        seed, w1e = seed_tip_position(kin, q)
        w2 = kin.tip_phi[1] @ q[kin.v_slices[1]]
        bound = 0.5 * w1e**2 * (kin.lengths[1] + abs(w2)) + w1e**4
        assert np.linalg.norm(kin.tip_position(q) - seed) <= bound + 1e-15


def test_seed_jacobian_5_45_at_zero_slope(deluca):
    """With w'₁ₑ = 0 the seed's J_θ (5.45) is exact; compare term by term."""
    kin = deluca.kinematics
    q = np.zeros(6)
    q[:2] = 0.4, -0.9
    q[kin.v_slices[1]] = [0.01, -0.003]  # link 2 bent, link 1 straight
    (L1, L2), (t1, t2) = kin.lengths, q[:2]
    w1, w2 = 0.0, kin.tip_phi[1] @ q[kin.v_slices[1]]
    s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t1 + t2), np.cos(t1 + t2)
    J_seed = np.array(
        [
            [-L1 * s1 - w1 * c1 - L2 * s12 - w2 * c12, -L2 * s12 - w2 * c12],
            [L1 * c1 - w1 * s1 + L2 * c12 - w2 * s12, L2 * c12 - w2 * s12],
        ]
    )
    np.testing.assert_allclose(kin.tip_jacobian(q)[:, :2], J_seed, atol=1e-14)


def test_link_points_start_at_base_and_end_at_tip(any_model):
    kin = any_model.kinematics
    q = random_configuration(any_model, np.random.default_rng(5))
    pts = kin.link_points(q, 10)
    assert pts.shape == (1 + 10 * any_model.n_links, 2)
    np.testing.assert_array_equal(pts[0], [0.0, 0.0])
    np.testing.assert_allclose(pts[-1], kin.tip_position(q), atol=1e-15)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all(steps > 0)
    assert steps.sum() >= sum(kin.lengths) * (1 - 1e-6)


def test_strain_is_the_mode_curvature(deluca):
    kin = deluca.kinematics
    C = kin.strain_matrix([(0, 0.0), (1, 0.0), (1, 0.25)])
    rng = np.random.default_rng(2)
    q = random_configuration(deluca, rng)
    v2 = q[kin.v_slices[1]]
    h = 1e-4
    w2 = lambda x: kin.shapes[1].evaluate(np.array([x]))[0] @ v2  # noqa: E731
    curvature_fd = (w2(0.25 + h) - 2 * w2(0.25) + w2(0.25 - h)) / h**2
    assert (C @ q)[2] == pytest.approx(curvature_fd, rel=1e-5)
    np.testing.assert_allclose((C @ q)[0], kin.shapes[0].at(0.0, 2) @ q[kin.v_slices[0]])
    assert np.all(C[:, :2] == 0.0)


def test_default_gauges_are_at_each_link_base(any_model):
    kin = any_model.kinematics
    C = kin.strain_matrix()
    assert C.shape == (any_model.n_links, any_model.n_coordinates)
    for i in range(any_model.n_links):
        np.testing.assert_array_equal(C[i, kin.v_slices[i]], kin.shapes[i].at(0.0, 2))
        # the base curvature of a clamped mode is never zero (it carries the bending moment)
        assert np.all(np.abs(kin.shapes[i].at(0.0, 2)) > 0.0)


@pytest.mark.parametrize("gauge", [(2, 0.0), (0, -0.1), (0, 0.6)])
def test_gauges_off_the_arm_are_rejected(deluca, gauge):
    with pytest.raises(ValueError, match="gauge 0"):
        deluca.kinematics.strain_matrix([gauge])


def test_tip_slopes_are_the_derivative_of_each_links_deflection_at_its_tip(physical_model):
    """w′_i(L_i) against a central difference of w_i(x) = Σ φ_ij(x) v_ij at the tip (the
    shape functions are analytic through x = L), for one state and for a batch."""
    kin = physical_model.kinematics
    rng = np.random.default_rng(11)
    qs = np.array([random_configuration(physical_model, rng) for _ in range(5)])
    h = 1e-5
    expected = np.array(
        [
            [
                (shape.at(L + h) - shape.at(L - h)) @ q[vs] / (2 * h)
                for shape, L, vs in zip(kin.shapes, kin.lengths, kin.v_slices, strict=True)
            ]
            for q in qs
        ]
    )
    np.testing.assert_allclose(kin.tip_slopes(qs), expected, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(kin.tip_slopes(qs[0]), expected[0], rtol=1e-7, atol=1e-12)
