"""Force control (5.55)–(5.59): a hand-computed law, the corrected (5.59), and F → F_d on deluca."""

import numpy as np
import pytest

from flexlink_control.laws.force import APPROACH, CONTACT, ForceController, ForceGains
from flexlink_control.laws.protocol import Reference, Sample
from flexlink_sim.compiled.dynamics import CompiledDynamics, pack_contact
from flexlink_sim.model.contact import ContactSurface

WALL = ContactSurface(np.array([0.8, 0.0]), np.array([1.0, 0.0]), stiffness=1000.0, damping=2.0)
GAINS = ForceGains(np.array([2.0, 0.5]), np.array([0.5, 0.05]))
UNUSED = Reference.setpoint(np.zeros(2))


def test_hand_computed_law_in_contact(deluca):
    """One sample in contact: one IK step (5.58), v_d from F_d, then (5.57) with −K_2 θ̇."""
    ctl = ForceController(deluca, WALL, GAINS, dt=1e-3, force=0.5)
    q = np.array([0.3, -1.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(20):  # Newton on θ1: the tip touches the wall, so contact holds at once
        p_tip, J = deluca.kinematics.tip(q)
        q[0] += (0.8 - p_tip[0]) / J[0, 0]
    qd = np.array([0.1, -0.2, 0.0, 0.0, 0.0, 0.0])
    p_tip = deluca.kinematics.tip_position(q)
    assert WALL.penetration(p_tip) >= -GAINS.contact_tolerance
    out = ctl.compute(Sample.from_state(0.0, q, qd, 2), UNUSED)
    assert ctl.phase == CONTACT
    # by hand: the target is the tip projected on the wall, pushed F_d / K_e into it
    p_d = np.array([0.8 + 0.5 / 1000.0, p_tip[1]])
    p, J = deluca.kinematics.tip(q)  # IK starts at θ_d = θ, v_d = 0
    theta_d = q[:2] + 1e-3 * 200.0 * J[:, :2].T @ (p_d - p)
    K = deluca.stiffness[2:, 2:]
    v_d = -np.linalg.solve(K, J[:, 2:].T @ np.array([1.0, 0.0])) * 0.5
    J_theta = deluca.kinematics.tip_jacobian(np.concatenate([theta_d, v_d]))[:, :2]
    tau = GAINS.k1 * (theta_d - q[:2]) - GAINS.k2 * qd[:2] + J_theta.T @ np.array([0.5, 0.0])
    np.testing.assert_allclose(out.terms["p_d"], p_d, atol=1e-15)
    np.testing.assert_allclose(out.terms["theta_d"], theta_d, rtol=1e-12)
    np.testing.assert_allclose(out.tau, tau, rtol=1e-10, atol=1e-14)


def test_free_motion_has_no_feedforward(deluca):
    ctl = ForceController(deluca, WALL, GAINS, dt=1e-3, force=0.5)
    q = np.array([0.8, -1.6, 0.0, 0.0, 0.0, 0.0])  # tip at x = 0.697: 10 cm from the wall
    out = ctl.compute(Sample.from_state(0.0, q, np.zeros(6), 2), UNUSED)
    assert ctl.phase == APPROACH
    np.testing.assert_allclose(out.tau, 0.0, atol=1e-12)  # at rest on the start of the path


def test_the_printed_modal_iteration_diverges_and_the_corrected_one_contracts(deluca):
    """(5.59) as printed iterates v_d with the iterate's own penetration: its loop gain
    K_e ηᵀJ_v K⁻¹ J_vᵀη is far above 1 on deluca, so the iteration diverges."""
    q = np.array([0.55, -1.3, 0.0, 0.0, 0.0, 0.0])
    _, J = deluca.kinematics.tip(q)
    Jvn = J[:, 2:].T @ WALL.unit_normal
    K = deluca.stiffness[2:, 2:]
    loop_gain = WALL.stiffness * Jvn @ np.linalg.solve(K, Jvn)
    assert loop_gain > 10.0
    v = np.zeros(4)
    for _ in range(5):  # printed: v ← −K⁻¹ K_e J_vn (p_n − p_en), linearised about v = 0
        depth = WALL.penetration(deluca.kinematics.tip_position(q)) + Jvn @ v
        v = -np.linalg.solve(K, Jvn) * WALL.stiffness * depth
    assert np.abs(v).max() > 1e3
    ctl = ForceController(deluca, WALL, GAINS, dt=1e-3, force=0.5)
    ctl.compute(Sample.from_state(0.0, q, np.zeros(6), 2), UNUSED)
    assert np.abs(ctl.v_d).max() < 0.1


def test_force_control_reaches_the_desired_force_on_deluca(deluca):
    """From 10 cm away: approach, contact, then F → F_d (20 s at 1 kHz, exact state). The
    arm is stepped by the compiled kernel, whose step in contact equals the numpy
    ``rk4_step`` over ``dynamics`` (tests/flexlink_sim/compiled/test_dynamics.py)."""
    f_d, dt = 0.5, 1e-3
    ctl = ForceController(deluca, WALL, GAINS, dt=dt, force=f_d)
    arm, wall = CompiledDynamics(deluca, ("rk4",)), pack_contact(WALL)
    zeros, rows = np.zeros(2), np.zeros((4, 2))
    x = np.zeros(12)
    x[:2] = [0.8, -1.6]
    forces, phases = [], []
    for k in range(20000):
        out = ctl.compute(Sample.from_state(k * dt, x[:6], x[6:], 2), UNUSED)
        x, ok = arm.rk4(x, out.tau, zeros, rows, k * dt, dt, 1, wall)
        assert ok
        force = deluca.tip_force(x[:6], x[6:], WALL)
        assert force is not None
        forces.append(force[0])
        phases.append(ctl.phase)
    forces_a = np.array(forces)
    first_contact = phases.index(CONTACT)
    assert 1.5 < first_contact * dt < 3.5  # 10 cm at 5 cm/s, then the arm catches up
    assert np.all(forces_a[: first_contact - 200] == 0.0)  # free motion before
    last = forces_a[-1000:]
    assert abs(last.mean() - f_d) < 0.005 * f_d
    assert last.std() < 0.005 * f_d
    # the deflection is the static one the law assumed: K v = −J_vᵀ η F
    np.testing.assert_allclose(x[2:6], ctl.v_d, atol=2e-3 * np.abs(ctl.v_d).max())


@pytest.mark.parametrize(
    "kwargs",
    [
        {"k1": [1.0, -1.0]},
        {"k2": [0.0, 1.0]},
        {"ik_gain": 0.0},
        {"ik_iterations": 0},
        {"approach_speed": float("nan")},
        {"contact_tolerance": -1e-3},
    ],
)
def test_invalid_gains_are_rejected(kwargs):
    base = {"k1": [1.0, 1.0], "k2": [1.0, 1.0]}
    base.update(kwargs)
    with pytest.raises(ValueError, match="must be"):
        ForceGains(np.array(base.pop("k1")), np.array(base.pop("k2")), **base)


def test_negative_force_is_rejected(deluca):
    ctl = ForceController(deluca, WALL, GAINS, dt=1e-3)
    with pytest.raises(ValueError, match=">= 0"):
        ctl.set_force(-1.0)
    assert ctl.force == 0.0
