"""The real-time host's timing figures: each tick's work, its overruns, where the time went
(pure: no ROS import; times are float seconds of a monotonic clock, passed in).

A tick is one period of the host's loop (:mod:`flexlink_control.suite.host`): the
simulator's step, the estimator's update, the active controller's update, the command
held for the next step, and the publishing of the tick's messages. Its **work** is the
time from the tick's start to the end of that; it **overran** when its work ended past
the next deadline (the next tick could not start on time). The **wake-up** is the tick's
start minus its deadline. In lockstep a tick is one step, and only the work is kept.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlink_sim.simulation.latency import LatencyHistogram

__all__ = ["STAGES", "TickStats"]

#: where a tick's work goes, in the order of the loop
STAGES = ("simulator", "filter", "law", "command", "record", "publish")


def _us(value: float | None) -> float | None:
    return None if value is None else round(value * 1e6, 1)


class TickStats:
    """Histograms of the ticks' work and wake-up, the overruns, and each stage's total time.

    Args:
        period_s: the loop's period (> 0); 0 in lockstep (no deadlines, no overruns).
    """

    def __init__(self, period_s: float = 0.0):
        if not period_s >= 0.0:
            raise ValueError(f"period must be >= 0, got {period_s}")
        self.period_s = period_s
        self.work = LatencyHistogram(bin_s=5e-6, limit_s=0.05)
        self.wake = LatencyHistogram(bin_s=5e-6, limit_s=0.05)
        self.stage_total_s = dict.fromkeys(STAGES, 0.0)
        self.ticks = 0
        self.overruns = 0
        self._window_ticks = 0
        self._window_overruns = 0

    def add(
        self, start_s: float, end_s: float, stages: Mapping[str, float], due_s: float | None = None
    ) -> None:
        """One tick that started at ``start_s`` and ended at ``end_s``, due at ``due_s``
        (None in lockstep), with its seconds by stage (names of :data:`STAGES`)."""
        self.ticks += 1
        self.work.add(end_s - start_s)
        if due_s is not None and self.period_s > 0.0:
            self.wake.add(start_s - due_s)
            if end_s > due_s + self.period_s:
                self.overruns += 1
        totals = self.stage_total_s
        for name, seconds in stages.items():
            if name in totals:
                totals[name] += seconds

    @property
    def overrun_percent(self) -> float:
        return 100.0 * self.overruns / self.ticks if self.ticks else 0.0

    def take_window(self) -> tuple[int, int]:
        """(ticks, overruns) since the last call."""
        ticks, overruns = self.ticks - self._window_ticks, self.overruns - self._window_overruns
        self._window_ticks, self._window_overruns = self.ticks, self.overruns
        return ticks, overruns

    def summary(self) -> dict[str, Any]:
        """Every figure, in µs: the work's p50, p99, p99.9 and max, the overruns, the
        wake-up p99, and each stage's mean."""
        work = self.work
        values: dict[str, Any] = {
            "ticks": self.ticks,
            "overruns": self.overruns,
            "overrun_percent": round(self.overrun_percent, 4),
            "work_p50_us": _us(work.percentile(50)),
            "work_p99_us": _us(work.percentile(99)),
            "work_p999_us": _us(work.percentile(99.9)),
            "work_max_us": _us(work.max_s) if work.count else None,
        }
        if self.period_s > 0.0:
            values["wake_p99_us"] = _us(self.wake.percentile(99))
        for name in STAGES:
            mean = self.stage_total_s[name] / self.ticks if self.ticks else None
            values[f"{name}_mean_us"] = _us(mean)
        return values

    def text(self) -> str:
        """One line: the ticks, the overruns, the work's percentiles and the stages' means."""
        v = self.summary()
        stages = ", ".join(f"{name} {v[f'{name}_mean_us']}" for name in STAGES)
        return (
            f"{v['ticks']} ticks, {v['overruns']} overruns ({v['overrun_percent']:.3g} %), tick work "
            f"p50 {v['work_p50_us']} p99 {v['work_p99_us']} p99.9 {v['work_p999_us']} "
            f"max {v['work_max_us']} µs; mean µs: {stages}"
        )
