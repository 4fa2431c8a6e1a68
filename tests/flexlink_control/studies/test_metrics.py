"""Run metrics against closed-form values of analytic responses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexlink_control.studies import metrics

DT = 1e-4
T = np.arange(0.0, 10.0 + DT / 2, DT)


def test_first_order_step_settles_at_tau_ln_50_with_no_overshoot():
    tau, target = 0.5, 2.0
    y = target * (1.0 - np.exp(-T / tau))
    (ts,) = metrics.settling_time(T, y, target, 0.0)
    assert ts == pytest.approx(tau * math.log(50.0), abs=2 * DT)
    assert metrics.overshoot_percent(y, target, 0.0) == [0.0]


def test_second_order_overshoot_is_the_closed_form_percentage():
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T))
    (os_,) = metrics.overshoot_percent(y, 1.0, 0.0)
    assert os_ == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-6)


def test_a_downward_step_is_measured_in_its_own_direction():
    y = -1.0 + np.exp(-T)  # from 0 to −1
    (os_,) = metrics.overshoot_percent(y, -1.0, 0.0)
    (ts,) = metrics.settling_time(T, y, -1.0, 0.0)
    assert os_ == 0.0
    assert ts == pytest.approx(math.log(50.0), abs=2 * DT)


def test_unsettled_and_zero_steps_have_no_settling_time():
    assert metrics.settling_time(T, np.sin(T), 0.5, 0.0) == [None]
    assert metrics.settling_time(T, np.ones_like(T), 1.0, 1.0) == [None]
    assert metrics.overshoot_percent(np.ones_like(T), 1.0, 1.0) == [None]


def test_iae_and_control_energy_are_the_integrals():
    tau = 0.5
    e = np.column_stack([np.exp(-T / tau), -2 * np.exp(-T / tau)])
    iae = metrics.iae(T, e)
    exact = tau * (1 - math.exp(-T[-1] / tau))
    assert iae == pytest.approx([exact, 2 * exact], rel=1e-6)
    t = np.linspace(0.0, 2 * math.pi, 20001)
    assert metrics.control_energy(t, np.sin(t))[0] == pytest.approx(math.pi, rel=1e-8)


def test_rms_window_and_relative_error():
    t = np.linspace(0.0, 10.0, 10001)
    y = 3.0 * np.sin(2 * math.pi * t)
    last = metrics.window(t, 5.0)
    assert t[last][0] == pytest.approx(5.0)
    assert metrics.rms(y[last])[0] == pytest.approx(3.0 / math.sqrt(2), rel=1e-3)
    assert metrics.relative_rms_error(1.1 * y, y) == pytest.approx(0.1)
    assert metrics.relative_rms_error(np.zeros(3), np.zeros(3)) == 0.0
    assert metrics.relative_rms_error(np.ones(3), np.zeros(3)) == math.inf
