"""Input shapers against the textbook formulas, and on a lightly damped one-mode plant
integrated numerically (not by the shaper's own residual formula)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexlink_control.laws.protocol import Reference
from flexlink_control.reference.shaping import ShaperError, design, residual_vibration

F, ZETA = 0.5, 0.02  # the design mode: 0.5 Hz, 2 % damping


def test_impulses_are_the_textbook_ones():
    K = math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA**2))
    half = 1.0 / (2 * F * math.sqrt(1 - ZETA**2))
    zv, zvd, zvdd = design("zv", [(F, ZETA)]), design("zvd", [(F, ZETA)]), design("zvdd", [(F, ZETA)])
    np.testing.assert_allclose(zv.amplitudes, np.array([1, K]) / (1 + K), rtol=1e-14)
    np.testing.assert_allclose(zv.times, [0, half], rtol=1e-14)
    np.testing.assert_allclose(zvd.amplitudes, np.array([1, 2 * K, K**2]) / (1 + K) ** 2, rtol=1e-14)
    np.testing.assert_allclose(zvd.times, [0, half, 2 * half], rtol=1e-14)
    np.testing.assert_allclose(
        zvdd.amplitudes, np.array([1, 3 * K, 3 * K**2, K**3]) / (1 + K) ** 3, rtol=1e-14
    )
    assert zvdd.duration == pytest.approx(3 * half)
    # undamped ZV: two equal halves a half period apart
    undamped = design("zv", [(2.0, 0.0)])
    np.testing.assert_allclose(undamped.amplitudes, [0.5, 0.5])
    np.testing.assert_allclose(undamped.times, [0.0, 0.25])


def test_two_modes_convolve_and_cancel_both():
    shaper = design("zv", [(0.5, 0.01), (2.0, 0.01)])
    assert shaper.amplitudes.sum() == pytest.approx(1.0)
    assert len(shaper.times) == 4
    assert residual_vibration(shaper, 0.5, 0.01) < 1e-12
    assert residual_vibration(shaper, 2.0, 0.01) < 1e-12


def residual(shaper, frequency_hz, zeta, periods=4):
    """The amplitude of the oscillation x − 1 of ẍ + 2ζωẋ + ω²x = ω²u(t) after the shaped
    step ends (u = Σ A_i H(t − t_i)), integrated with solve_ivp and fitted to
    e^{−ζωτ}(C cos ω_d τ + S sin ω_d τ), τ = t − t_N, over ``periods`` periods; divided by
    the same for an unshaped step at t_N."""
    w = 2 * math.pi * frequency_hz
    sigma, wd = zeta * w, w * math.sqrt(1 - zeta**2)

    def amplitude(amplitudes, times):
        """Integrated piecewise between the impulses (u is constant on each piece)."""

        def rhs(t, y, u):
            return [y[1], w * w * (u - y[0]) - 2 * zeta * w * y[1]]

        t_n, t_end = times[-1], times[-1] + periods / frequency_hz
        y = np.zeros(2)
        for k, (a, b) in enumerate(zip(times, [*times[1:], t_end], strict=True)):
            u = float(amplitudes[: k + 1].sum())
            if b <= a:  # two impulses at one time
                continue
            sol = solve_ivp(
                rhs, (a, b), y, args=(u,), method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True
            )
            y = sol.y[:, -1]
        tau = np.linspace(0.0, t_end - t_n, 2000)
        basis = np.exp(-sigma * tau)[:, None] * np.stack([np.cos(wd * tau), np.sin(wd * tau)], axis=1)
        coef, *_ = np.linalg.lstsq(basis, sol.sol(t_n + tau)[0] - 1.0, rcond=None)
        return float(np.hypot(*coef))

    return amplitude(shaper.amplitudes, shaper.times) / amplitude(
        np.array([1.0]), np.array([shaper.times[-1]])
    )


@pytest.mark.slow
def test_a_zv_shaped_step_leaves_no_vibration_and_the_robust_shapers_tolerate_errors():
    """At the design frequency the shaped step leaves nothing (< 1e-6 of a step's); with
    the plant's frequency 10 % and 20 % off, the residual grows, as the closed form says
    (within 2 %), and ZVD and ZVDD leave much less than ZV."""
    shapers = {kind: design(kind, [(F, ZETA)]) for kind in ("zv", "zvd", "zvdd")}
    assert residual(shapers["zv"], F, ZETA) < 1e-6
    table = {}
    for kind, shaper in shapers.items():
        for error in (-0.2, -0.1, 0.1, 0.2):
            measured = residual(shaper, F * (1 + error), ZETA)
            predicted = residual_vibration(shaper, F * (1 + error), ZETA)
            assert measured == pytest.approx(predicted, rel=0.02, abs=1e-6)
            table[kind, error] = measured
    for error in (-0.2, -0.1, 0.1, 0.2):
        assert table["zvd", error] < 0.5 * table["zv", error]
        assert table["zvdd", error] < table["zvd", error]
    assert 0.25 < table["zv", 0.2] < 0.35  # ZV at +20 %: 30 % of the step's vibration


def test_a_shaped_reference_ends_where_it_was_going_later_by_the_shaper():
    shaper = design("zvd", [(F, ZETA)])

    def step(t: float) -> Reference:
        return Reference.setpoint(np.array([1.0 if t >= 0.0 else 0.0, -2.0 if t >= 0.0 else 0.0]))

    np.testing.assert_allclose(shaper.shape(step, -0.1).theta, [0.0, 0.0])
    np.testing.assert_allclose(shaper.shape(step, shaper.duration).theta, [1.0, -2.0])
    middle = shaper.shape(step, 0.5 * shaper.duration).theta
    assert 0.0 < middle[0] < 1.0


@pytest.mark.parametrize(
    ("kind", "modes", "message"),
    [
        ("ei", [(1.0, 0.0)], "one of zv, zvd, zvdd"),
        ("zv", [], "at least one mode"),
        ("zv", [(0.0, 0.01)], "> 0 Hz"),
        ("zv", [(1.0, 1.0)], r"in \[0, 1\)"),
        ("zv", [(np.nan, 0.0)], "> 0 Hz"),
    ],
)
def test_a_shaper_that_cannot_be_designed_is_refused(kind, modes, message):
    with pytest.raises(ShaperError, match=message):
        design(kind, modes)


def test_a_controllers_shaper_is_designed_from_the_arms_locked_modes_at_the_setpoint():
    from flexlink_control.node.spec import reference_schedule, shaper_for
    from flexlink_msgs_py.parameters.table import ParameterError
    from flexlink_sim.model.modal import locked_joint_modes

    from ...conftest import model_of

    model = model_of("single")
    values = {
        "shaper": "zvd",
        "shaper_modes": 1,
        "setpoint": [0.0],
        "move_duration": 0.0,
        "move_start": 0.0,
        "waypoint_times": [],
        "waypoint_positions": [],
    }
    modes = locked_joint_modes(model)
    f, zeta = modes.frequencies_hz[0], modes.damping_ratios[0]
    shaper = shaper_for(model, values)
    assert shaper is not None
    np.testing.assert_allclose(
        shaper.times, np.array([0, 1, 2]) / (2 * f * math.sqrt(1 - zeta**2)), rtol=1e-12
    )
    assert shaper_for(model, {**values, "shaper": ""}) is None
    with pytest.raises(ParameterError, match="3 modes wanted, the arm has 2"):
        shaper_for(model, {**values, "shaper_modes": 3})
    # a step of the set-point, shaped: a staircase that arrives T later
    schedule = reference_schedule(model, {**values, "shaper": "zv"})
    schedule.sample(0.0, np.array([0.0]))  # the first answer: at rest at the set-point
    schedule.set_point(Reference.setpoint(np.array([1.0])), at=1.0)
    half = 1.0 / (2 * f * math.sqrt(1 - zeta**2))
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert schedule.sample(0.99).theta[0] == 0.0
    assert schedule.sample(1.0 + 0.5 * half).theta[0] == pytest.approx(1 / (1 + K))
    assert schedule.sample(1.0 + half + 1e-9).theta[0] == pytest.approx(1.0)
