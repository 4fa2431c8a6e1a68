"""DeadlineTimer on explicit times: absolute deadlines, no drift, skipped periods counted."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.runtime.deadlines import DeadlineTimer


def test_deadlines_are_absolute_and_a_late_call_does_not_drift_them():
    calls: list[int] = []
    timer = DeadlineTimer(1e-3, lambda: calls.append(1))
    assert timer.wait_s(0.0) is None
    assert not timer.run_due(5.0)  # not started
    timer.start(10.0)
    assert timer.wait_s(10.0) == pytest.approx(1e-3)
    assert not timer.run_due(10.0009)
    assert timer.run_due(10.0014)  # 0.4 ms late
    assert timer.next_s == pytest.approx(10.002)  # still on the grid
    assert timer.wait_s(10.0014) == pytest.approx(0.6e-3)
    assert not timer.run_due(10.0019)
    assert timer.run_due(10.0020)
    assert len(calls) == 2
    assert timer.skipped == 0


def test_a_call_later_than_a_period_skips_the_passed_deadlines_and_counts_them():
    timer = DeadlineTimer(1e-3, lambda: None)
    timer.start(0.0)
    assert timer.run_due(0.0035)  # deadlines at 1, 2, 3 ms passed: one call, two skipped
    assert timer.skipped == 2
    assert timer.next_s == pytest.approx(0.004)
    assert timer.wait_s(0.005) == 0.0
    timer.cancel()
    assert not timer.run_due(1.0)


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan"), float("inf")])
def test_a_period_must_be_positive_and_finite(period: float):
    with pytest.raises(ValueError, match="period"):
        DeadlineTimer(period, lambda: None)
