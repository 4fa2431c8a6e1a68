"""Compliant surface (5.47): one-sided, along the normal, validated."""

import numpy as np
import pytest

from flexlink_sim.model.contact import ContactSurface


def surface(**kw):
    args = {"point": np.array([0.5, 0.0]), "normal": np.array([2.0, 0.0]), "stiffness": 1e3}
    args.update(kw)
    return ContactSurface(**args)


def test_force_is_5_47_inside_and_zero_outside():
    s = surface()
    np.testing.assert_allclose(s.unit_normal, [1.0, 0.0])
    np.testing.assert_allclose(s.force(np.array([0.503, 0.2]), np.zeros(2)), [3.0, 0.0])  # K_e ηηᵀ(p − p_e)
    np.testing.assert_array_equal(s.force(np.array([0.49, 0.0]), np.zeros(2)), [0.0, 0.0])
    assert s.penetration(np.array([0.49, 0.0])) == pytest.approx(-0.01)


def test_oblique_normal_projects_the_penetration():
    eta = np.array([1.0, 1.0]) / np.sqrt(2)
    s = surface(point=np.zeros(2), normal=eta)
    p = np.array([0.01, -0.004])
    np.testing.assert_allclose(s.force(p, np.zeros(2)), 1e3 * eta * (eta @ p))


def test_damping_adds_but_never_pulls():
    s = surface(damping=10.0)
    p = np.array([0.501, 0.0])
    np.testing.assert_allclose(s.force(p, np.array([0.1, 0.0])), [2.0, 0.0])  # 1 + 10·0.1
    np.testing.assert_array_equal(s.force(p, np.array([-1.0, 0.0])), [0.0, 0.0])  # would pull: clipped


@pytest.mark.parametrize(
    "kw",
    [
        {"normal": np.zeros(2)},
        {"normal": np.array([np.nan, 1.0])},
        {"point": np.array([0.0, 0.0, 0.0])},
        {"stiffness": 0.0},
        {"stiffness": float("inf")},
        {"damping": -1.0},
    ],
)
def test_invalid_surfaces_are_rejected(kw):
    with pytest.raises(ValueError, match="contact"):
        surface(**kw)
