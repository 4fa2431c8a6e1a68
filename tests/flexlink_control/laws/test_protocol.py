"""The common controller interface: every law conforms, and the adapters add nothing."""

import numpy as np
import pytest

from flexlink_control.laws.energy import EnergyController, EnergyGains
from flexlink_control.laws.force import ForceController, ForceGains
from flexlink_control.laws.inverse_dynamics import (
    InverseDynamicsController,
    InverseDynamicsGains,
    inverse_dynamics_torque,
)
from flexlink_control.laws.protocol import INPUTS, Controller, Reference, Sample
from flexlink_control.laws.sliding_mode import SlidingModeController, SlidingModeGains, sliding_mode_torque
from flexlink_sim.model.contact import ContactSurface

TWO = np.array([1.0, 2.0])


def make(name, model):
    if name == "inverse_dynamics":
        return InverseDynamicsController(model, InverseDynamicsGains(TWO, TWO))
    if name == "sliding_mode":
        return SlidingModeController(model, SlidingModeGains(TWO, TWO, TWO, boundary="tanh"))
    if name == "energy":
        return EnergyController(EnergyGains(TWO, TWO, TWO))
    wall = ContactSurface(np.array([0.8, 0.0]), np.array([1.0, 0.0]), 1000.0)
    return ForceController(model, wall, ForceGains(TWO, TWO), dt=1e-3, force=0.5)


NAMES = ("inverse_dynamics", "sliding_mode", "energy", "force")


@pytest.mark.parametrize("name", NAMES)
def test_every_law_implements_the_interface(name, deluca):
    ctl = make(name, deluca)
    assert isinstance(ctl, Controller)
    assert ctl.inputs
    assert ctl.inputs <= set(INPUTS)
    rng = np.random.default_rng(3)
    q, qd = rng.normal(scale=0.1, size=6), rng.normal(scale=0.1, size=6)
    sample = Sample(0.0, q[:2], qd[:2], q=q, qd=qd, strain=rng.normal(size=2))
    out = ctl.compute(sample, Reference.setpoint(np.array([0.2, 0.3])))
    assert out.tau.shape == (2,)
    assert np.all(np.isfinite(out.tau))
    ctl.reset()


@pytest.mark.parametrize("name", ["inverse_dynamics", "sliding_mode", "force"])
def test_state_laws_refuse_a_sample_without_the_state(name, deluca):
    with pytest.raises(ValueError, match="state"):
        make(name, deluca).compute(Sample(0.0, np.zeros(2), np.zeros(2)), Reference.setpoint(np.zeros(2)))


def test_energy_law_refuses_a_sample_without_strain(deluca):
    with pytest.raises(ValueError, match="strain"):
        make("energy", deluca).compute(Sample(0.0, np.zeros(2), np.zeros(2)), Reference.setpoint(np.zeros(2)))


def test_adapters_equal_the_functions(deluca):
    rng = np.random.default_rng(4)
    q, qd = rng.normal(scale=0.1, size=6), rng.normal(scale=0.1, size=6)
    ref = Reference(np.array([0.2, 0.3]), np.array([0.1, 0.0]), np.array([0.0, -0.1]))
    sample = Sample.from_state(1.0, q, qd, 2)
    idc = make("inverse_dynamics", deluca)
    expected = inverse_dynamics_torque(deluca, q, qd, ref.theta, ref.theta_dot, ref.theta_ddot, idc.gains)
    np.testing.assert_array_equal(idc.compute(sample, ref).tau, expected)
    smc = make("sliding_mode", deluca)
    direct = sliding_mode_torque(deluca, q, qd, ref.theta, ref.theta_dot, ref.theta_ddot, smc.gains)
    out = smc.compute(sample, ref)
    np.testing.assert_array_equal(out.tau, direct.tau)
    np.testing.assert_array_equal(out.terms["f_hat"], direct.f_hat)


def test_energy_reset_clears_the_integral():
    ctl = EnergyController(EnergyGains(TWO, TWO, TWO))
    ref = Reference.setpoint(np.zeros(2))
    for k in range(3):
        ctl.compute(Sample(0.1 * k, np.zeros(2), np.ones(2), strain=np.ones(2)), ref)
    assert np.all(ctl.integral > 0)
    ctl.reset()
    np.testing.assert_array_equal(ctl.integral, 0.0)
    # after a reset, time may restart (a re-activation in a new run)
    ctl.compute(Sample(0.0, np.zeros(2), np.ones(2), strain=np.ones(2)), ref)


@pytest.mark.parametrize(
    ("theta", "rate", "acc"),
    [([0.0, np.nan], [0.0, 0.0], [0.0, 0.0]), ([0.0, 0.0], [0.0], [0.0, 0.0]), ([[0.0]], [0.0], [0.0])],
)
def test_invalid_references_are_rejected(theta, rate, acc):
    with pytest.raises(ValueError, match="must"):
        Reference(np.array(theta), np.array(rate), np.array(acc))
