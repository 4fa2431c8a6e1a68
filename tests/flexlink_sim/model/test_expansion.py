"""The precomputed tensor form of M, F, G equals the defining point-mass sums, for one
arm and for a batch, and the batched dynamics equals the per-arm dynamics."""

import dataclasses

import numpy as np
import pytest

from flexlink_sim.model.dynamics import AssumedModesModel, build_model, dynamics
from flexlink_sim.model.expansion import cholesky_solve
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import load_preset


def arm(
    name: str, gravity: float = 0.0, links: int | None = None, geometric: bool = False
) -> AssumedModesModel:
    """A preset, optionally with gravity, or extended to ``links`` links (copies of the
    last link and hub), so pairs of frames beyond (1, 2) are exercised; the geometric
    stiffness off unless ``geometric``."""
    p = load_preset(name)
    if links is not None:
        extra = links - p.n_links
        p = dataclasses.replace(
            p,
            links=p.links + (p.links[-1],) * extra,
            hub_inertia=p.hub_inertia + (p.hub_inertia[-1],) * extra,
            hub_mass=p.hub_mass + (p.hub_mass[-1],) * extra,
        )
    model = build_model(dataclasses.replace(p, gravity=gravity, geometric_stiffness=geometric))
    assert isinstance(model, AssumedModesModel)
    return model


ARMS = {
    "deluca": lambda: arm("deluca"),
    "deluca_gravity": lambda: arm("deluca", 9.81),
    "single_gravity": lambda: arm("single", 9.81),
    "three_links_gravity": lambda: arm("deluca", 9.81, links=3),
    "three_links_geometric": lambda: arm("deluca", links=3, geometric=True),
}
#: the point-mass sums are of the linear-deformation kinematics (no foreshortening)
LINEAR = [name for name in ARMS if "geometric" not in name]


def states(model, rng, count, deflection=0.05):
    n, N = model.n_links, model.n_coordinates
    q = np.concatenate(
        [rng.uniform(-np.pi, np.pi, (n, count)), rng.normal(scale=deflection, size=(N - n, count))]
    )
    return q, rng.normal(size=(N, count))


@pytest.mark.parametrize("name", LINEAR)
def test_tensor_form_equals_the_point_mass_sums(name):
    model = ARMS[name]()
    rng = np.random.default_rng(21)
    Q, QD = states(model, rng, 6)
    for q, qd in zip(Q.T, QD.T, strict=True):
        M_ref, h_ref = model.point_sums(q, qd, mass=True, bias=True, gravity=True)
        M, h = model.mass_matrix_and_bias(q, qd)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-13 * np.abs(M_ref).max())
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-12 * max(np.abs(h_ref).max(), 1.0))
        np.testing.assert_allclose(model.mass_matrix(q), M_ref, rtol=0, atol=1e-13 * np.abs(M_ref).max())
        _, G_ref = model.point_sums(q, None, mass=False, bias=False, gravity=True)
        np.testing.assert_allclose(
            model.gravity(q), G_ref, rtol=0, atol=1e-12 * max(np.abs(G_ref).max(), 1.0)
        )


@pytest.mark.parametrize("name", ["deluca_gravity", "three_links_gravity", "three_links_geometric"])
def test_a_batch_equals_each_arm_alone(name):
    model = ARMS[name]()
    Q, QD = states(model, np.random.default_rng(22), 5)
    M, h = model.mass_matrix_and_bias(Q, QD)
    assert M.shape == (model.n_coordinates, model.n_coordinates, 5)
    for b in range(5):
        M_b, h_b = model.mass_matrix_and_bias(Q[:, b], QD[:, b])
        np.testing.assert_allclose(M[..., b], M_b, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(h[:, b], h_b, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("preset", ["deluca", "book"])
def test_batched_rk4_step_equals_the_per_arm_steps(preset, request):
    model = request.getfixturevalue(preset)
    rng = np.random.default_rng(23)
    Q, QD = states(model, rng, 4, deflection=0.01)
    X = np.concatenate([Q, QD])
    U = rng.normal(size=(model.n_links, 4))
    X1 = rk4_step(dynamics, 0.0, X, 1e-3, U, model)
    for b in range(4):
        np.testing.assert_allclose(
            X1[:, b], rk4_step(dynamics, 0.0, X[:, b], 1e-3, U[:, b], model), rtol=1e-12, atol=1e-14
        )


def test_cholesky_solve_matches_lapack_and_refuses_an_indefinite_matrix():
    rng = np.random.default_rng(24)
    X = rng.normal(size=(6, 6, 50))
    A = np.einsum("ikb,jkb->ijb", X, X) + 0.1 * np.eye(6)[..., None]
    b = rng.normal(size=(6, 50))
    x = cholesky_solve(A, b)
    for k in range(50):
        np.testing.assert_allclose(x[:, k], np.linalg.solve(A[..., k], b[:, k]), rtol=1e-9, atol=1e-11)
    A[0, 0, 7] = -1.0
    with pytest.raises(np.linalg.LinAlgError, match="positive definite"):
        cholesky_solve(A, b)


def test_batched_contact_is_refused_not_silently_wrong(deluca):
    from flexlink_sim.model.contact import ContactSurface

    X = np.zeros((2 * deluca.n_coordinates, 3))
    wall = ContactSurface(
        point=np.array([0.9, 0.0]), normal=np.array([-1.0, 0.0]), stiffness=100.0, damping=1.0
    )
    with pytest.raises(ValueError, match="batch"):
        dynamics(0.0, X, np.zeros((2, 3)), deluca, wall)
