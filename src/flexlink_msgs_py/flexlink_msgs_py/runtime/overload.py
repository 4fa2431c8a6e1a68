"""Is a loop keeping real time? A verdict per window, with its figures (pure: no ROS import).

A node feeds :meth:`OverloadWatch.window` once per status period (1 s) with what the
window held: the simulated time it advanced and the wall time it took (the real-time
factor), and how many periods it had and missed (the simulator's missed periods; a
controller's or the estimator's overruns, a computation longer than the period). A
window below ``min_real_time_factor`` or above ``max_missed_fraction`` is overloaded.
The watch says when that starts (WARN, with the figures) and when it ends (OK), and
keeps the count for the run's verdict (:meth:`OverloadWatch.run_verdict`).

The defaults: 0.98× real time is 20 ms lost per second, beyond what a healthy run loses
here (docs/performance.md: a 1 kHz deluca suite keeps 1.00×); 1 % of periods missed is
10 a second at 1 kHz, where a healthy run misses none to a few.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

__all__ = ["MAX_MISSED_FRACTION", "MIN_REAL_TIME_FACTOR", "ComputeLoad", "LoadWindow", "OverloadWatch"]

MIN_REAL_TIME_FACTOR = 0.98
MAX_MISSED_FRACTION = 0.01


@dataclass(frozen=True)
class LoadWindow:
    """One window's figures and verdict."""

    wall_s: float
    factor: float | None  # simulated / wall time; None where it does not apply
    missed: int
    periods: int
    overloaded: bool

    @property
    def missed_fraction(self) -> float:
        return self.missed / self.periods if self.periods else 0.0

    def text(self, what: str = "periods missed") -> str:
        """``0.59× real time, 48 of 100 periods missed (48 %) over 1.0 s``."""
        parts = [] if self.factor is None else [f"{self.factor:.2f}× real time"]
        parts.append(f"{self.missed} of {self.periods} {what} ({100 * self.missed_fraction:.0f} %)")
        return ", ".join(parts) + f" over {self.wall_s:.1f} s"


class OverloadWatch:
    """Windows in, transitions out: :meth:`window` returns the window and whether the
    overload started (``"WARN"``), ended (``"OK"``) or neither (``None``)."""

    def __init__(
        self,
        min_real_time_factor: float = MIN_REAL_TIME_FACTOR,
        max_missed_fraction: float = MAX_MISSED_FRACTION,
    ) -> None:
        if not 0.0 < min_real_time_factor <= 1.0 or not 0.0 <= max_missed_fraction < 1.0:
            raise ValueError(
                f"need 0 < min_real_time_factor <= 1 and 0 <= max_missed_fraction < 1, got "
                f"{min_real_time_factor}, {max_missed_fraction}"
            )
        self.min_factor, self.max_missed = min_real_time_factor, max_missed_fraction
        self.overloaded = False
        self.windows = 0
        self.overloaded_windows = 0
        self._last: tuple[float, float | None, int, int] | None = None

    def judge(self, factor: float | None, missed: int, periods: int) -> bool:
        slow = factor is not None and factor < self.min_factor
        return slow or (periods > 0 and missed / periods > self.max_missed)

    def window(
        self, wall_s: float, factor: float | None, missed: int, periods: int
    ) -> tuple[LoadWindow, str | None]:
        w = LoadWindow(wall_s, factor, missed, periods, self.judge(factor, missed, periods))
        self.windows += 1
        self.overloaded_windows += int(w.overloaded)
        change = None
        if w.overloaded != self.overloaded:
            change = "WARN" if w.overloaded else "OK"
        self.overloaded = w.overloaded
        return w, change

    def totals(
        self, wall_s: float, sim_s: float | None, missed: int, periods: int
    ) -> tuple[LoadWindow, str | None] | None:
        """:meth:`window` from running totals (wall and simulated time [s], missed periods,
        periods): the window is what changed since the last call (None on the first)."""
        last, self._last = self._last, (wall_s, sim_s, missed, periods)
        if last is None or wall_s <= last[0]:
            return None
        dwall = wall_s - last[0]
        factor = None if sim_s is None or last[1] is None else (sim_s - last[1]) / dwall
        return self.window(dwall, factor, missed - last[2], periods - last[3])

    def run_verdict(self, wall_s: float, factor: float | None, missed: int, periods: int) -> LoadWindow:
        """The whole run judged as one window."""
        return LoadWindow(wall_s, factor, missed, periods, self.judge(factor, missed, periods))


class ComputeLoad:
    """A node's computation per input against the input period (a controller's answer,
    the estimator's step), judged once per status period (:meth:`tick`).

    The period is learnt from the inputs' stamps: the median of the times between
    consecutive stamps since the start (or the last :meth:`forget`). Not the shortest,
    which a publisher catching up on missed periods makes short (a 1 kHz suite here gave
    0.81 ms as its 10th percentile), nor the last. A node that falls behind works off its
    subscription's queue, so most gaps it sees are still the period; one slower than the
    period from its very first input, and dropping most inputs, learns a longer one (the
    simulator's late commands still show that). An overrun is a computation longer than
    the period."""

    PERCENTILE = 0.5

    def __init__(self, watch: OverloadWatch | None = None) -> None:
        self.watch = watch or OverloadWatch()
        self.samples = 0
        self.overruns = 0
        self.worst_s = 0.0  # of the last window
        self.period_s = float("inf")
        self._spacings: Counter[int] = Counter()  # between stamps, in 10 µs
        self._window: list[float] = []
        self._last_stamp: int | None = None
        self._last_tick: float | None = None

    def forget(self) -> None:
        """Time jumped: the stamps before mean nothing for the period."""
        self._last_stamp, self.period_s = None, float("inf")
        self._spacings.clear()

    def record(self, stamp_ns: int, seconds: float) -> None:
        """One input stamped ``stamp_ns`` took ``seconds`` to handle."""
        last, self._last_stamp = self._last_stamp, stamp_ns
        if last is None or stamp_ns <= last:
            return
        self._spacings[(stamp_ns - last) // 10_000] += 1
        self._window.append(seconds)

    def _period(self) -> float:
        total = sum(self._spacings.values())
        if not total:
            return float("inf")
        rank, seen = max(1, math.ceil(self.PERCENTILE * total)), 0
        for tens_of_us in sorted(self._spacings):
            seen += self._spacings[tens_of_us]
            if seen >= rank:
                return max(tens_of_us, 1) * 1e-5
        raise AssertionError("unreachable")

    def tick(self, wall_s: float) -> tuple[LoadWindow, str | None] | None:
        """The window since the last tick (None on the first)."""
        window, self._window = self._window, []
        last, self._last_tick = self._last_tick, wall_s
        if last is None or wall_s <= last:
            return None
        self.period_s = self._period()
        over = sum(1 for s in window if s > self.period_s)
        self.samples += len(window)
        self.overruns += over
        self.worst_s = max(window, default=0.0)
        return self.watch.window(wall_s - last, None, over, len(window))

    def status(self, wall_s: float, ok_text: str) -> tuple[bool, str, bool]:
        """This status period's (WARN?, text, whether the overload just started): the
        figures while the computations overrun, "keeping up again" once when they stop,
        else ``ok_text``."""
        judged = self.tick(wall_s)
        if judged is None:
            return False, ok_text, False
        window, change = judged
        figures = window.text("computations longer than their period")
        if window.overloaded:
            longest = f"the longest {self.worst_s * 1e3:.2f} ms, the period {self.period_s * 1e3:.2f} ms"
            return True, f"not keeping up: {figures}, {longest}", change == "WARN"
        if change == "OK":
            return False, f"keeping up again: {figures}", False
        return False, ok_text, False
