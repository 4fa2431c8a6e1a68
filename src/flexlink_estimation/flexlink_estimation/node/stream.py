"""The estimator's view of its measurement stream (pure: no ROS import).

Each joined measurement has a stamp; what the filter does with it depends on the stamps
before it (:meth:`MeasurementStream.classify`):

* the first stamp, or the first after a reset: **restart** the filter from the measured
  joints;
* the stamp of the last step again: a **duplicate** (a lockstep re-send), answered with
  the last estimate again, not filtered twice;
* a stamp going backwards: a **time jump**, restart;
* a gap of up to ``max_bridged`` periods: **predict** across it (one prediction per
  period), then update; a longer gap is a time jump, restart.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

__all__ = ["Action", "MeasurementStream", "StreamStep"]


class Action(Enum):
    RESTART = "restart"
    PREDICT = "predict"
    DUPLICATE = "duplicate"


@dataclass(frozen=True)
class StreamStep:
    """What to do with one measurement.

    Attributes:
        periods: predictions before the update (``PREDICT`` only; ≥ 1).
        jump: why the stream jumped (for a diagnostic), or None.
        backwards: the jump went back in time.
    """

    action: Action
    periods: int = 0
    jump: str | None = None
    backwards: bool = False


class MeasurementStream:
    """Stamps [ns] of the steps taken, ``dt_ns`` apart when nothing is lost."""

    def __init__(self, dt_ns: int, max_bridged: int):
        if dt_ns < 1 or max_bridged < 1:
            raise ValueError(f"need dt_ns >= 1 and max_bridged >= 1, got {dt_ns}, {max_bridged}")
        self.dt_ns = dt_ns
        self.max_bridged = max_bridged
        self.last_stamp: int | None = None
        self.duplicates = 0
        self.time_jumps = 0

    @property
    def window_ns(self) -> int:
        """The longest gap bridged by predictions [ns]."""
        return self.max_bridged * self.dt_ns

    def classify(self, stamp: int) -> StreamStep:
        last = self.last_stamp
        if last is None:
            return StreamStep(Action.RESTART)
        if stamp == last:
            self.duplicates += 1
            return StreamStep(Action.DUPLICATE)
        if stamp < last:
            self.time_jumps += 1
            return StreamStep(Action.RESTART, jump="time went backwards: filter reset", backwards=True)
        periods = round((stamp - last) / self.dt_ns)
        if periods > self.max_bridged:
            self.time_jumps += 1
            return StreamStep(Action.RESTART, jump=f"gap of {periods} periods: filter reset")
        return StreamStep(Action.PREDICT, periods=max(periods, 1))

    def stepped(self, stamp: int) -> None:
        """The filter has taken ``stamp``."""
        self.last_stamp = stamp

    def reset(self) -> None:
        """Restart from the next measurement (``~/reset``, a jump of the clock)."""
        self.last_stamp = None

    def clock_jumped(self, had_pending: bool) -> bool:
        """The node's clock jumped: True (and counted) when anything was built on the old
        time, the filter's track or pending measurements."""
        if self.last_stamp is None and not had_pending:
            return False
        self.last_stamp = None
        self.time_jumps += 1
        return True
