"""A periodic callback on absolute monotonic deadlines (pure: no ROS import).

The simulator's real-time loop runs on :class:`DeadlineTimer` instead of a ROS timer: the
spin loop (:class:`flexlink_msgs_py.runtime.runner.Spinner`) waits in the executor until the
next deadline ``t0 + k·period`` and then calls the callback. A ROS timer costs ~190 µs
of CPU per tick on these machines, waiting in ``spin_once(timeout)`` ~65 µs
(docs/performance.md). Deadlines never drift: a late call does not push the next one
back; a call later than a whole period skips the deadlines that passed (as a ROS timer
does), and they are counted.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["DeadlineTimer"]


class DeadlineTimer:
    """Calls ``callback()`` at ``start + k·period_s`` [s, monotonic], k = 1, 2, …

    Args:
        period_s: > 0.
        callback: what to call at each deadline.
    """

    def __init__(self, period_s: float, callback: Callable[[], None]):
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period must be > 0, got {period_s}")
        self.period_s = period_s
        self.callback = callback
        self.next_s: float | None = None  # None: not started
        self.skipped = 0
        self.calls = 0
        self.due_s: float | None = None  # the deadline of the call running (or the last)

    def start(self, now: float) -> None:
        """The first deadline is one period after ``now``."""
        self.next_s = now + self.period_s

    def wait_s(self, now: float) -> float | None:
        """Seconds until the next deadline (0 if it passed; None when not started)."""
        return None if self.next_s is None else max(0.0, self.next_s - now)

    def run_due(self, now: float) -> bool:
        """Call the callback if its deadline has come; True if it was called."""
        if self.next_s is None or now < self.next_s:
            return False
        behind = int((now - self.next_s) / self.period_s)  # whole periods missed
        self.skipped += behind
        self.due_s = self.next_s + behind * self.period_s
        self.next_s += (behind + 1) * self.period_s
        self.calls += 1
        self.callback()
        return True

    def cancel(self) -> None:
        self.next_s = None
