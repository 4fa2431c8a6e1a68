"""The small-deflection model's validity figures and the watch the simulator keeps."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_sim.model.checks import InvalidValueError
from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.params import load_preset
from flexlink_sim.model.validity import (
    RETURN_FRACTION,
    ValidityBound,
    ValidityWatch,
    deflection_figures,
    outside,
)
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

from ...conftest import model_of


def test_the_figures_are_the_tip_offset_and_slope_of_a_straight_arms_links():
    """With the joints at 0, link 1's tip in the base frame is (L₁, w₁(L₁)): w/L is its y
    over L; the slope is the angle the next link's frame turns by (the kinematics' α)."""
    model = build_model(load_preset("deluca"))
    kin = model.kinematics
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = np.concatenate([np.zeros(2), rng.normal(scale=0.05, size=4)])
        slopes, ratios = deflection_figures(kin, q)
        tip_1 = kin.link_points(q, 4)[4]
        assert ratios[0] == pytest.approx(abs(tip_1[1]) / kin.lengths[0], rel=1e-12)
        assert slopes[0] == pytest.approx(abs(kin.angles(q)[1]), rel=1e-12)
    batch = rng.normal(scale=0.05, size=(7, 6))
    s, r = deflection_figures(kin, batch)
    assert s.shape == r.shape == (7, 2)
    np.testing.assert_allclose(s[3], deflection_figures(kin, batch[3])[0])


def test_the_watch_counts_steps_outside_and_reports_each_change_of_side():
    model = build_model(load_preset("single"))
    bound = ValidityBound()
    watch = ValidityWatch(model.kinematics, bound)
    phi = model.kinematics.tip_phi[0]
    amplitude = 0.15 * model.kinematics.lengths[0] / phi[0]  # w/L = 0.15 at the crest, mode 1
    t = np.arange(200) * 1e-2
    events = []
    for k, tk in enumerate(t):
        q = np.array([0.0, amplitude * np.sin(2 * np.pi * tk), 0.0])
        e = watch.check(k, float(tk), q)
        if e is not None:
            events.append(e)
    slopes, ratios = deflection_figures(
        model.kinematics, np.array([[0.0, amplitude * np.sin(2 * np.pi * x), 0.0] for x in t])
    )
    mask = outside(bound, slopes, ratios)
    assert watch.steps_outside == int(mask.sum())
    # left at the first step past a bound, back at the first with every figure under
    # RETURN_FRACTION of its bound
    worst = np.maximum(slopes / bound.max_tip_slope, ratios / bound.max_deflection_ratio).max(axis=1)
    expected, inside = [], True
    for k, x in enumerate(worst):
        if (inside and x > 1.0) or (not inside and x <= RETURN_FRACTION):
            inside = not inside
            expected.append((k, not inside))
    assert [(e.step, e.left) for e in events] == expected
    assert watch.excursions == sum(e.left for e in events) == 4
    changes = [k for k, _ in expected]
    assert watch.first_left_s == pytest.approx(t[changes[0]])
    assert watch.max_deflection_ratio == pytest.approx(ratios.max(), rel=1e-12)
    text = events[0].text(bound)
    assert text.startswith(f"left the small-deflection model at step {changes[0]} (t = ")
    assert "link 1 tip slope" in text
    assert "w/L ≤ 0.1" in text
    assert events[1].text(bound).startswith("back within")


def test_a_figure_hovering_about_its_bound_is_one_excursion_said_with_its_excess():
    """w/L between 0.98 and 1.0001 of its bound for 2 s: one excursion, one report, and the
    figure that rounds to its bound is said to be over it."""
    model = build_model(load_preset("single"))
    bound = ValidityBound()
    watch = ValidityWatch(model.kinematics, bound)
    phi = model.kinematics.tip_phi[0]
    unit = bound.max_deflection_ratio * model.kinematics.lengths[0] / phi[0]  # w/L at the bound
    events = []
    for k in range(200):
        level = 1.0001 if k % 10 < 5 else 0.98
        e = watch.check(k, k * 1e-2, np.array([0.0, level * unit, 0.0]))
        if e is not None:
            events.append(e)
    assert len(events) == 1
    assert watch.excursions == 1
    assert watch.steps_outside == 100
    text = events[0].text(bound)
    assert "w/L 0.1, w/L 0.01 % over its bound (tip slope ≤ 0.15 rad, w/L ≤ 0.1)" in text
    assert "tip slope" not in text.split(", w/L 0.1,")[1].split("(")[0]  # the slope is not over
    back = watch.check(200, 2.0, np.array([0.0, 0.9 * unit, 0.0]))
    assert back is not None
    assert not back.left


@pytest.mark.parametrize(("slope", "ratio"), [(0.0, 0.1), (2.0, 0.1), (0.1, 0.0), (0.1, 1.5), (np.nan, 0.1)])
def test_a_bound_outside_its_range_is_refused(slope, ratio):
    with pytest.raises(InvalidValueError):
        ValidityBound(slope, ratio)


def config(model, x0=None, validity=ValidityBound()):
    n, N = model.n_links, model.n_coordinates
    return SimConfig(
        dt=1e-3,
        x0=np.zeros(2 * N) if x0 is None else x0,
        max_effort=np.full(n, 10.0),
        gauges=(),
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise.none(n, 0),
        validity=validity,
    )


def test_the_simulator_watches_physical_arms_from_their_initial_state():
    model = build_model(load_preset("deluca"))
    x0 = np.zeros(12)
    x0[2] = 0.3  # link 1 tip slope 0.197 rad
    sim = Simulator(model, config(model, x0))
    assert sim.excursion is not None
    assert sim.excursion.left
    assert sim.excursion.step == 0
    sim.step(np.zeros(2))
    assert sim.excursion is None  # still outside: no change
    assert sim.validity is not None
    assert sim.validity.steps_outside == 2
    assert Simulator(model, config(model, x0, validity=None)).validity is None
    book = model_of("book")
    assert Simulator(book, config(book)).validity is None  # its coordinates are not deflections
