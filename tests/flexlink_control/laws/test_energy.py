"""Energy-based control (5.23): a hand-computed case, and the Lyapunov decrease of its proof."""

import numpy as np
import pytest

from flexlink_control.laws.energy import EnergyController, EnergyGains
from flexlink_sim.model.dynamics import dynamics
from flexlink_sim.model.integrators import rk4_step

SEED_GAINS = EnergyGains(np.array([1.9, 5.6]), np.array([7.2, 23.3]), np.array([0.1, 0.1]))  # §5.2.5.2


def test_hand_computed_torques_and_trapezoidal_integral():
    ctrl = EnergyController(EnergyGains(np.array([2.0, 3.0]), np.array([1.0, 0.5]), np.array([0.5, 4.0])))
    theta_d = np.array([1.0, -1.0])
    tau0 = ctrl.torque(0.0, np.array([0.5, 0.0]), np.array([0.2, -0.4]), np.array([0.3, 0.1]), theta_d)
    # I = 0 at the first sample
    np.testing.assert_allclose(tau0, [-2.0 * -0.5 - 1.0 * 0.2, -3.0 * 1.0 - 0.5 * -0.4])
    tau1 = ctrl.torque(0.1, np.array([0.6, 0.1]), np.array([0.4, -0.2]), np.array([0.5, -0.2]), theta_d)
    integral = 0.5 * 0.1 * (np.array([0.2 * 0.3, -0.4 * 0.1]) + np.array([0.4 * 0.5, -0.2 * -0.2]))
    np.testing.assert_allclose(ctrl.integral, integral)
    expected = [
        -2.0 * -0.4 - 1.0 * 0.4 - 0.5 * 0.5 * integral[0],
        -3.0 * 1.1 - 0.5 * -0.2 - 4.0 * -0.2 * integral[1],
    ]
    np.testing.assert_allclose(tau1, expected)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.integral, 0.0)
    ctrl.torque(1.0, np.zeros(2), np.zeros(2), np.zeros(2), theta_d)
    with pytest.raises(ValueError, match="backwards"):
        ctrl.torque(0.5, np.zeros(2), np.zeros(2), np.zeros(2), theta_d)


def closed_loop_power_balance(model, strain_sign: float, seconds: float = 3.0, dt: float = 2.5e-4):
    """Continuous closed loop of (5.23) with the integral I as a state. Returns V(t) of
    (5.24) and the dissipation ∫(Σ K_d θ̇² + q̇ᵀ D q̇) dt the proof predicts for it.

    Gains suit deluca: its joint 2 sees a tiny effective inertia (2.3e-4 kg·m²), so the
    seed's K_d = 23.3 would make the loop stiff (~1e5 rad/s); the proof holds for any
    positive gains."""
    g = EnergyGains(np.array([0.5, 0.2]), np.array([0.05, 0.02]), np.array([2.0, 2.0]))
    theta_d = np.array([0.2, 0.3])
    C = model.kinematics.strain_matrix()  # base curvature of each link
    N = model.n_coordinates

    def f(t, z):
        x, integral = z[: 2 * N], z[2 * N : 2 * N + 2]
        q, qd = x[:N], x[N:]
        w2, theta, theta_dot = C @ q, q[:2], qd[:2]
        tau = -g.kp * (theta - theta_d) - g.kd * theta_dot - strain_sign * g.ki * w2 * integral
        dissipation = np.sum(g.kd * theta_dot**2) + qd @ model.damping @ qd
        return np.concatenate([dynamics(t, x, tau, model), theta_dot * w2, [dissipation]])

    def lyapunov(z):
        x, integral = z[: 2 * N], z[2 * N : 2 * N + 2]
        return (
            model.energy(x) + 0.5 * np.sum(g.kp * (x[:2] - theta_d) ** 2) + 0.5 * np.sum(g.ki * integral**2)
        )

    z = np.zeros(2 * N + 3)
    z[N : N + 2] = [0.5, -0.8]  # start moving, with energy in the links to exchange
    z[2:6] = [0.01, 0.002, -0.01, 0.001]
    V, dissipated = [lyapunov(z)], [0.0]
    for k in range(round(seconds / dt)):
        z = rk4_step(f, k * dt, z, dt)
        V.append(lyapunov(z))
        dissipated.append(z[-1])
    return np.array(V), np.array(dissipated)


def test_lyapunov_function_decreases_by_exactly_the_predicted_dissipation(deluca):
    """V(t) − V(0) = −∫ (Σ K_d θ̇² + q̇ᵀ D q̇) dt (5.28, with the links' structural damping)."""
    V, dissipated = closed_loop_power_balance(deluca, strain_sign=+1.0)
    np.testing.assert_allclose(V - V[0], -dissipated, atol=1e-8 * V[0])
    assert np.all(np.diff(V) <= 1e-12 * V[0])
    assert V[-1] < 0.9 * V[0]


def test_the_printed_double_minus_would_break_the_proof(deluca):
    """With the strain term's sign flipped the balance fails by 2 ∫ K_i w″ I θ̇ dt."""
    V, dissipated = closed_loop_power_balance(deluca, strain_sign=-1.0)
    assert np.abs(V - V[0] + dissipated).max() > 1e-4 * V[0]


@pytest.mark.parametrize(
    ("kp", "kd", "ki"),
    [
        ([1.0], [1.0, 1.0], [1.0, 1.0]),
        ([1.0, 1.0], [0.0, 1.0], [1.0, 1.0]),
        ([1.0, 1.0], [1.0, 1.0], [np.nan, 1.0]),
    ],
)
def test_invalid_gains_are_rejected(kp, kd, ki):
    with pytest.raises(ValueError, match=r"gains|equal length"):
        EnergyGains(np.array(kp), np.array(kd), np.array(ki))
