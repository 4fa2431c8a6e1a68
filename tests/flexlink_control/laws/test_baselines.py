"""The baseline plugins (joint PD, LQR): their laws against closed forms and an
independent design, and the closed loop on the pure core (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from flexlink_control.laws import plugins
from flexlink_control.laws.baselines import (
    JointPD,
    JointPDGains,
    LQRController,
    LQRWeights,
    linearise,
    lqr_design,
)
from flexlink_control.laws.protocol import LawError, Reference, Sample
from flexlink_sim.model.dynamics import build_model, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import load_preset

WEIGHTS = LQRWeights(q_theta=100.0, q_modes=0.0, q_theta_dot=1.0, q_modes_dot=1.0, r=1.0)
DT = 1e-3


@pytest.fixture(scope="module")
def deluca():
    return build_model(load_preset("deluca"))


def test_both_baselines_are_plugins_of_this_package():
    for name in ("joint_pd", "lqr"):
        assert plugins.get(name).package == "flexlink_control"


def test_joint_pd_is_the_rigid_arm_law_plus_strain_rate_damping():
    g = JointPDGains(np.array([2.0, 1.0]), np.array([0.5, 0.2]), np.array([0.0, 0.3]))
    sample = Sample(0.0, np.array([0.1, 0.2]), np.array([0.4, -0.1]), strain_rate=np.array([1.0, 2.0]))
    ref = Reference(np.array([0.3, 0.5]), np.array([0.1, 0.0]), np.zeros(2))
    tau = JointPD(g).compute(sample, ref).tau
    expected = (
        g.kp * (ref.theta - sample.theta) + g.kd * (ref.theta_dot - sample.theta_dot) - g.ks * [1.0, 2.0]
    )
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-15)
    with pytest.raises(LawError, match="strain rate"):
        JointPD(g).compute(Sample(0.0, sample.theta, sample.theta_dot), ref)


def test_the_linearisation_at_rest_is_the_analytic_one(deluca):
    """No gravity, at rest: ẍ = M⁻¹(B τ − D q̇ − K q), so A = [[0, I], [−M⁻¹K, −M⁻¹D]],
    B = [[0], [M⁻¹ S]] with M at the set-point (the Coriolis terms vanish at q̇ = 0)."""
    N, n = deluca.n_coordinates, deluca.n_links
    q = np.array([0.2, 0.3, 0, 0, 0, 0], dtype=float)
    A, B = linearise(deluca, q, np.zeros(n))
    Minv = np.linalg.inv(deluca.mass_matrix(q))
    A_exact = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ deluca.stiffness, -Minv @ deluca.damping]])
    B_exact = np.vstack([np.zeros((N, n)), Minv @ deluca.input_matrix])
    np.testing.assert_allclose(A, A_exact, rtol=1e-6, atol=1e-6 * np.abs(A_exact).max())
    np.testing.assert_allclose(B, B_exact, rtol=1e-6, atol=1e-9)


def test_the_lqr_gain_is_the_dare_solution(deluca):
    """Against an independent design: scipy.signal's ZOH discretisation of the analytic
    (A, B), scipy's DARE, K = (R + BᵀPB)⁻¹BᵀPA; and the Riccati residual is zero."""
    theta_d = np.array([0.2, 0.3])
    K, q_star, u_star, P = lqr_design(deluca, theta_d, WEIGHTS, DT)
    N, n = deluca.n_coordinates, deluca.n_links
    np.testing.assert_allclose(q_star, [0.2, 0.3, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(u_star, 0.0, atol=1e-15)
    Minv = np.linalg.inv(deluca.mass_matrix(q_star))
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-Minv @ deluca.stiffness, -Minv @ deluca.damping]])
    B = np.vstack([np.zeros((N, n)), Minv @ deluca.input_matrix])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(2 * N), np.zeros((2 * N, n))), DT, method="zoh")
    Q, R = WEIGHTS.matrices(n, N)
    P_ref = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    K_ref = np.linalg.solve(R + Bd.T @ P_ref @ Bd, Bd.T @ P_ref @ Ad)
    np.testing.assert_allclose(K, K_ref, rtol=1e-5, atol=1e-6 * np.abs(K_ref).max())
    residual = Ad.T @ P @ Ad - P - Ad.T @ P @ Bd @ K + Q
    assert np.abs(residual).max() < 1e-6 * np.abs(P).max()
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1.0  # the closed loop is stable


def test_lqr_brings_the_flexible_arm_to_the_setpoint(deluca):
    """Closed loop on the pure core: sampled at 1 kHz, held over each RK4 step."""
    theta_d = np.array([0.2, 0.3])
    law = LQRController(deluca, WEIGHTS, theta_d, DT)
    N, n = deluca.n_coordinates, deluca.n_links
    x = np.zeros(2 * N)
    ref = Reference.setpoint(theta_d)
    for k in range(8000):
        tau = law.compute(Sample.from_state(k * DT, x[:N], x[N:], n), ref).tau
        x = rk4_step(dynamics, k * DT, x, DT, tau, deluca)
    np.testing.assert_allclose(x[:n], theta_d, atol=1e-4)  # 2e-5 rad after 8 s
    assert np.abs(x[N:]).max() < 5e-3  # and the modes' rates damped (1.7e-3)


def test_new_weights_are_a_new_design(deluca):
    law = LQRController(deluca, WEIGHTS, np.array([0.2, 0.3]), DT)
    before = law.K.copy()
    law.gains = LQRWeights(q_theta=10.0, q_modes=0.0, q_theta_dot=1.0, q_modes_dot=0.0, r=1.0)
    assert not np.allclose(law.K, before)
    with pytest.raises(ValueError, match="R > 0"):
        LQRWeights(1.0, 0.0, 1.0, 0.0, r=0.0)
