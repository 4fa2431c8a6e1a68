"""The host's tick figures, on injected times (no clock, no ROS)."""

from __future__ import annotations

import pytest

from flexlink_control.suite.tick_stats import STAGES, TickStats

PERIOD = 1e-3


def test_a_tick_overruns_only_when_its_work_ends_past_the_next_deadline():
    stats = TickStats(PERIOD)
    stats.add(0.0, 0.9e-3, {}, due_s=0.0)  # ends before the next deadline
    stats.add(1.2e-3, 1.99e-3, {}, due_s=1e-3)  # woke late, still ended in time
    stats.add(2.0e-3, 3.01e-3, {}, due_s=2e-3)  # past 3 ms: overran
    assert stats.ticks == 3
    assert stats.overruns == 1
    assert stats.overrun_percent == pytest.approx(100 / 3)
    values = stats.summary()
    assert values["work_max_us"] == pytest.approx(1010.0, abs=0.1)
    assert values["wake_p99_us"] == pytest.approx(200.0, abs=5.0)


def test_lockstep_has_no_deadlines_and_no_overruns():
    stats = TickStats(0.0)
    for k in range(100):
        stats.add(k * 1.0, k * 1.0 + 5e-3, {}, due_s=None)
    assert stats.overruns == 0
    assert "wake_p99_us" not in stats.summary()


def test_percentiles_and_stage_means_in_microseconds():
    stats = TickStats(PERIOD)
    for k in range(1000):  # work 100 µs, one tick in a hundred 500 µs
        work = 500e-6 if k % 100 == 0 else 100e-6
        stats.add(k * PERIOD, k * PERIOD + work, {"simulator": 40e-6, "law": 20e-6, "other": 1.0}, k * PERIOD)
    v = stats.summary()
    assert v["work_p50_us"] == pytest.approx(100.0, abs=5.0)
    assert v["work_p99_us"] == pytest.approx(100.0, abs=5.0)
    assert v["work_p999_us"] == pytest.approx(500.0, abs=5.0)
    assert v["simulator_mean_us"] == pytest.approx(40.0)
    assert v["law_mean_us"] == pytest.approx(20.0)
    assert v["filter_mean_us"] == 0.0
    assert {f"{s}_mean_us" for s in STAGES} <= set(v)  # an unknown stage is not one
    assert "other_mean_us" not in v


def test_the_window_counts_since_the_last_look():
    stats = TickStats(PERIOD)
    stats.add(0.0, 2.5e-3, {}, due_s=0.0)
    assert stats.take_window() == (1, 1)
    stats.add(1e-3, 1.1e-3, {}, due_s=1e-3)
    assert stats.take_window() == (1, 0)
    assert stats.text().startswith("2 ticks, 1 overruns (50 %), tick work p50 ")


def test_a_negative_period_is_refused():
    with pytest.raises(ValueError, match="period must be >= 0"):
        TickStats(-1.0)
