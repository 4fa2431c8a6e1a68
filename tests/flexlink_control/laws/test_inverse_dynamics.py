"""Inverse-dynamics control (5.9–5.10) makes θ obey ë + K_d ė + K_p e = 0 exactly (5.12)."""

import numpy as np
import pytest

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_sim.model.dynamics import dynamics
from flexlink_sim.model.integrators import integrate_rk4


def closed_form_error(e0, ed0, kp, kd, t):
    """Solution of ë + kd ė + kp e = 0 with distinct characteristic roots (real or complex)."""
    disc = np.emath.sqrt(kd**2 - 4 * kp)
    r1, r2 = (-kd + disc) / 2, (-kd - disc) / 2
    assert abs(r1 - r2) > 1e-9
    c1 = (ed0 - r2 * e0) / (r1 - r2)
    c2 = e0 - c1
    return np.real(c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t))


def closed_loop(t, x, _u, model, gains, reference):
    q, qd = x[model.index.q], x[model.index.qd]
    tau = inverse_dynamics_torque(model, q, qd, *reference(t), gains)
    return dynamics(t, x, tau, model)


# The seed's gains: §5.2.5.1 (under-damped) and §5.3.4.1 (over-damped).
SEED_GAINS = {"5.2.5.1": ([0.2, 0.2], [0.1, 0.1]), "5.3.4.1": ([10.5, 15.5], [10.9, 15.0])}


@pytest.mark.parametrize("run", SEED_GAINS)
def test_set_point_error_follows_the_closed_form(any_model, run):
    n = any_model.n_links
    kp, kd = (np.array(g[:n]) for g in SEED_GAINS[run])
    gains = InverseDynamicsGains(kp, kd)
    theta_d = np.array([1.0, 1.4])[:n]
    zeros = np.zeros(n)
    x0 = np.zeros(2 * any_model.n_coordinates)
    x0[any_model.index.v] = 0.002
    x0[any_model.index.theta_dot] = 0.3
    dt, steps = 1e-3, 4000
    t, xs = integrate_rk4(
        closed_loop, x0, 0.0, dt, steps, None, any_model, gains, lambda _t: (theta_d, zeros, zeros)
    )
    for j in range(n):
        e = closed_form_error(-theta_d[j], 0.3, kp[j], kd[j], t)
        np.testing.assert_allclose(xs[:, j] - theta_d[j], e, atol=1e-8)


def test_tracking_error_follows_the_closed_form(deluca):
    gains = InverseDynamicsGains(np.array([4.0, 9.0]), np.array([3.0, 5.0]))
    w = 1.3

    def reference(t):
        return (
            np.array([0.5 * np.sin(w * t), 0.2 * np.cos(w * t)]),
            np.array([0.5 * w * np.cos(w * t), -0.2 * w * np.sin(w * t)]),
            np.array([-0.5 * w**2 * np.sin(w * t), -0.2 * w**2 * np.cos(w * t)]),
        )

    x0 = np.zeros(12)
    x0[:2] = [0.1, -0.1]
    t, xs = integrate_rk4(closed_loop, x0, 0.0, 5e-4, 6000, None, deluca, gains, reference)
    th_d0, thd_d0, _ = reference(0.0)
    ref = np.array([reference(tk)[0] for tk in t])
    for j in range(2):
        e = closed_form_error(x0[j] - th_d0[j], -thd_d0[j], gains.kp[j], gains.kd[j], t)
        np.testing.assert_allclose(xs[:, j] - ref[:, j], e, atol=1e-8)


def test_law_matches_5_9_for_the_book(book):
    """For constant M and F = 0 the law is (5.9) with the sign of (5.8)."""
    rng = np.random.default_rng(0)
    q, qd = rng.normal(size=6), rng.normal(size=6)
    gains = InverseDynamicsGains(np.array([0.2, 0.2]), np.array([0.1, 0.1]))
    theta_d, z = np.array([1.0, 1.4]), np.zeros(2)
    M = book.mass_matrix(q)
    M11, M12, M21, M22 = M[:2, :2], M[:2, 2:], M[2:, :2], M[2:, 2:]
    D, K = book.damping[2:, 2:], book.stiffness[2:, 2:]
    u0 = -gains.kd * qd[:2] - gains.kp * (q[:2] - theta_d)
    inv = np.linalg.inv(M22)
    expected = -M12 @ inv @ D @ qd[2:] - M12 @ inv @ K @ q[2:] + (M11 - M12 @ inv @ M21) @ u0
    np.testing.assert_allclose(
        inverse_dynamics_torque(book, q, qd, theta_d, z, z, gains), expected, rtol=1e-12
    )


@pytest.mark.parametrize(
    ("kp", "kd"),
    [([0.2], [0.1, 0.1]), ([0.0, 1.0], [1.0, 1.0]), ([1.0, 1.0], [-1.0, 1.0]), ([np.nan, 1.0], [1.0, 1.0])],
)
def test_invalid_gains_are_rejected(kp, kd):
    with pytest.raises(ValueError, match=r"gains|kp"):
        InverseDynamicsGains(np.array(kp), np.array(kd))


def test_gains_for_the_wrong_number_of_joints_are_rejected(deluca):
    gains = InverseDynamicsGains(np.array([1.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="joints"):
        inverse_dynamics_torque(
            deluca, np.zeros(6), np.zeros(6), np.zeros(1), np.zeros(1), np.zeros(1), gains
        )
