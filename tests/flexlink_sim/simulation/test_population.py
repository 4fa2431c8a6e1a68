"""The batched population equals single arms built with the varied parameters."""

import dataclasses

import numpy as np
import pytest

from flexlink_sim.model.dynamics import build_model, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import load_preset
from flexlink_sim.simulation.population import ArmPopulation, SineDisturbance


def varied(name, stiffness, damping, payload=None):
    """The same arm built from scratch with EI × stiffness and ζ × damping per link."""
    p = load_preset(name)
    links = tuple(
        dataclasses.replace(
            link, flexural_rigidity=link.flexural_rigidity * k, damping_ratio=link.damping_ratio * d
        )
        for link, k, d in zip(p.links, stiffness, damping, strict=True)
    )
    p = dataclasses.replace(p, links=links)
    if payload is not None:
        p = dataclasses.replace(p, payload_mass=payload)
    return build_model(p)


def test_stiffness_and_damping_variations_equal_arms_built_with_them(deluca):
    rng = np.random.default_rng(41)
    B = 4
    k = rng.uniform(0.7, 1.3, (2, B))
    d = rng.uniform(0.5, 1.5, (2, B))
    pop = ArmPopulation(deluca, B, stiffness_scale=k, damping_scale=d, chunk=3)
    x = np.concatenate(
        [rng.normal(scale=0.3, size=(2, B)), rng.normal(scale=0.01, size=(4, B)), rng.normal(size=(6, B))]
    )
    u = rng.normal(size=(2, B))
    x1 = pop.step(0.0, x, u, 1e-3)
    for b in range(B):
        arm = varied("deluca", k[:, b], d[:, b])
        np.testing.assert_allclose(
            x1[:, b], rk4_step(dynamics, 0.0, x[:, b], 1e-3, u[:, b], arm), rtol=1e-11, atol=1e-13
        )


def test_a_payload_variation_adds_a_point_mass_at_the_tip(deluca):
    """With the nominal mode shapes (a Ritz basis) a payload change δm adds δm J_tipᵀ J_tip
    to M and δm J_tipᵀ J̇_tip q̇ to h, J_tip from the kinematics, not the expansion."""
    rng = np.random.default_rng(42)
    masses = np.array([0.0, 0.05, 0.1, 0.3])
    pop = ArmPopulation(deluca, 4, payload_mass=masses)
    q = np.concatenate([rng.normal(scale=0.3, size=(2, 4)), rng.normal(scale=0.01, size=(4, 4))])
    qd = rng.normal(size=(6, 4))
    xdot = pop.dynamics(0.0, np.concatenate([q, qd]), np.zeros((2, 4)))
    kin = deluca.kinematics
    for b, m in enumerate(masses):
        _, jacobians, accels = kin.evaluate(kin.tips, q[:, b], qd[:, b])
        J, a0 = jacobians[-1][-1], accels[-1][-1]
        delta = m - deluca.params.payload_mass
        M, h = deluca.mass_matrix_and_bias(q[:, b], qd[:, b])
        M = M + delta * J.T @ J
        h = h + delta * J.T @ a0
        rhs = -h - deluca.damping @ qd[:, b] - deluca.stiffness @ q[:, b]
        np.testing.assert_allclose(xdot[6:, b], np.linalg.solve(M, rhs), rtol=1e-10, atol=1e-12)
    # the nominal payload reproduces the preset's own model
    nominal = ArmPopulation(deluca, 1, payload_mass=np.array([deluca.params.payload_mass]))
    x = np.concatenate([q[:, :1], qd[:, :1]])
    np.testing.assert_allclose(
        nominal.dynamics(0.0, x, np.zeros((2, 1)))[:, 0],
        dynamics(0.0, x[:, 0], np.zeros(2), deluca),
        rtol=1e-12,
    )


def test_a_hub_inertia_variation_adds_its_rotary_inertia(deluca):
    """δJ_i a_i a_iᵀ added to M, a_i hub i's row of the angle map; hub 1's shapes do not
    depend on it (it sits on the base), so there the population is the arm built with it."""
    rng = np.random.default_rng(43)
    J = np.array([[0.1, 0.05, 0.2], [0.1, 0.15, 0.02]])
    pop = ArmPopulation(deluca, 3, hub_inertia=J)
    q = np.concatenate([rng.normal(scale=0.3, size=(2, 3)), rng.normal(scale=0.01, size=(4, 3))])
    qd = rng.normal(size=(6, 3))
    xdot = pop.dynamics(0.0, np.concatenate([q, qd]), np.zeros((2, 3)))
    A = deluca.kinematics.angle_map
    for b in range(3):
        M, h = deluca.mass_matrix_and_bias(q[:, b], qd[:, b])
        for i in range(2):
            M = M + (J[i, b] - deluca.params.hub_inertia[i]) * np.outer(A[i], A[i])
        rhs = -h - deluca.damping @ qd[:, b] - deluca.stiffness @ q[:, b]
        np.testing.assert_allclose(xdot[6:, b], np.linalg.solve(M, rhs), rtol=1e-10, atol=1e-12)
    p = dataclasses.replace(load_preset("deluca"), hub_inertia=(0.13, 0.1))
    built = build_model(p)
    x = np.concatenate([q[:, :1], qd[:, :1]])
    one = ArmPopulation(deluca, 1, hub_inertia=np.array([[0.13], [0.1]]))
    np.testing.assert_allclose(
        one.dynamics(0.0, x, np.zeros((2, 1)))[:, 0], dynamics(0.0, x[:, 0], np.zeros(2), built), rtol=1e-11
    )


def test_the_disturbance_enters_as_a_joint_torque(book):
    B = 3
    dist = SineDisturbance(np.full((2, B), 0.3), np.ones((2, B)), np.zeros((2, B)))
    pop = ArmPopulation(book, B)
    x = np.zeros((12, B))
    u = np.zeros((2, B))
    expected = rk4_step(lambda t, x: dynamics(t, x, np.full(2, 0.3) * np.cos(t), book), 0.5, x[:, 0], 1e-3)
    np.testing.assert_allclose(pop.step(0.5, x, u, 1e-3, dist)[:, 1], expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stiffness_scale": np.ones((2, 2))}, "stiffness_scale must have shape"),
        ({"damping_scale": np.full((2, 3), np.nan)}, "damping_scale must be finite"),
        ({"stiffness_scale": np.zeros((2, 3))}, "> 0"),
        ({"payload_mass": np.array([0.1, -0.1, 0.1])}, "payload_mass must be finite and >= 0"),
        ({"hub_inertia": np.full((2, 3), -0.1)}, "hub_inertia must be finite and >= 0"),
    ],
)
def test_bad_variations_are_refused(deluca, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ArmPopulation(deluca, 3, **kwargs)


def test_a_payload_or_hub_variation_of_the_book_is_refused(book):
    with pytest.raises(ValueError, match="assumed-modes"):
        ArmPopulation(book, 2, payload_mass=np.ones(2))
    with pytest.raises(ValueError, match="assumed-modes"):
        ArmPopulation(book, 2, hub_inertia=np.ones((2, 2)))
