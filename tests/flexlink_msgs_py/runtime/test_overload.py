"""The real-time verdicts (pure): windows, their transitions, compute overruns."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.runtime.overload import ComputeLoad, OverloadWatch


def test_windows_warn_when_slow_or_missing_and_say_ok_once_after():
    watch = OverloadWatch()
    assert watch.window(1.0, 1.0, 0, 1000)[1] is None
    w, change = watch.window(1.0, 0.59, 410, 1000)
    assert (w.overloaded, change) == (True, "WARN")
    assert w.text() == "0.59× real time, 410 of 1000 periods missed (41 %) over 1.0 s"
    assert watch.window(1.0, 0.99, 20, 1000)[1] is None  # still overloaded: 2 % missed
    assert watch.window(1.0, 1.0, 10, 1000)[1] == "OK"  # 1 % is the limit, not over it
    assert watch.window(1.0, 1.0, 0, 1000)[1] is None
    assert (watch.windows, watch.overloaded_windows) == (5, 2)


def test_totals_are_turned_into_windows():
    watch = OverloadWatch(0.9, 0.05)
    assert watch.totals(10.0, 0.0, 0, 0) is None  # the first call only starts
    w, change = watch.totals(11.0, 0.8, 100, 1000)
    assert (w.factor, w.missed, w.periods, change) == (pytest.approx(0.8), 100, 1000, "WARN")
    w, change = watch.totals(12.0, 1.75, 100, 2000)
    assert (w.factor, w.missed, change) == (pytest.approx(0.95), 0, "OK")
    assert watch.run_verdict(2.0, 0.875, 100, 2000).overloaded  # 5 %: not over it, but 0.875 < 0.9


def test_bad_limits_are_refused():
    for bad in ((0.0, 0.01), (1.5, 0.01), (0.98, 1.0), (0.98, -0.1)):
        with pytest.raises(ValueError, match="min_real_time_factor"):
            OverloadWatch(*bad)


MS = 1_000_000


def test_the_period_is_learnt_from_the_stamps_robust_to_bursts_and_drops():
    load = ComputeLoad()
    load.record(0, 1e-4)  # the first input has no period yet
    assert load.tick(0.0) is None  # the first tick only starts
    t = 0
    for k in range(100):  # 1 ms; every 20th a catch-up burst (0.1 ms), every 10th a drop (3 ms)
        t += MS // 10 if k % 20 == 0 else 3 * MS if k % 10 == 5 else MS
        load.record(t, 1e-4)
    w, change = load.tick(1.0)
    assert load.period_s == pytest.approx(1e-3)
    assert (w.missed, w.periods, change) == (0, 100, None)
    load.record(t - MS, 1.0)  # time went back: not a period, not a sample
    assert load.tick(2.0)[0].periods == 0
    load.forget()  # a jump of the clock: learnt again
    load.record(10_000 * MS, 1e-4)
    load.record(10_005 * MS, 1e-4)
    load.tick(3.0)
    assert load.period_s == pytest.approx(5e-3)


def test_compute_status_warns_once_with_the_figures_then_says_ok_once():
    load = ComputeLoad()
    assert load.status(0.0, "running") == (False, "running", False)
    for k in range(101):
        load.record(k * MS, 1e-4)
    assert load.status(1.0, "running") == (False, "running", False)  # keeping up
    for k in range(101, 111):
        load.record(k * MS, 2e-3)  # longer than the 1 ms learnt
    warn, text, started = load.status(2.0, "running")
    assert (warn, started) == (True, True)
    expected = "not keeping up: 10 of 10 computations longer than their period (100 %) over 1.0 s"
    assert text == f"{expected}, the longest 2.00 ms, the period 1.00 ms"
    for k in range(111, 211):
        load.record(k * MS, 1e-4)
    again = "keeping up again: 0 of 100 computations longer than their period (0 %) over 1.0 s"
    assert load.status(3.0, "running") == (False, again, False)
    assert load.status(4.0, "running") == (False, "running", False)  # and quiet after
    assert (load.samples, load.overruns) == (210, 10)
