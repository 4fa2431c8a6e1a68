"""The one rule for an input's stamp against the receiving node's own clock (pure: no ROS
import).

A node keeps order by stamps: a controller answers each state once, newest first, and a
stamp older than the last one answered is no news. One message stamped far ahead of the
real ones (2147483000 s) therefore silenced every controller for good, active and
standby, and through a fake ``joint_states`` the estimator published estimates stamped
there, which silenced them too. So a stamp more than ``max_stamp_lead`` ahead of the node's
clock (sim time in lockstep, the wall clock in real time) is refused before it is used:
counted, said on ``/diagnostics``, and never remembered, so later valid inputs go on.
Backwards and duplicate stamps stay the stream's business (a re-send, a reset).
"""

from __future__ import annotations

from flexlink_msgs_py.parameters.table import Bound, Param

__all__ = ["MAX_STAMP_LEAD", "FutureStamps"]

#: the parameter, the same in every node that checks its inputs' stamps
MAX_STAMP_LEAD = Param(
    "max_stamp_lead",
    "float",
    1.0,
    "an input stamped more than this ahead of the node's clock (sim time in lockstep, the "
    "wall clock in real time) is refused and counted (future_inputs): one far-future stamp "
    "would otherwise silence every later input; raise it for hosts whose clocks differ more",
    "s",
    Bound(1e-3, 3600.0),
)


class FutureStamps:
    """Refuses stamps more than ``max_lead_s`` ahead of the node's clock; counts them.

    Attributes:
        refused: stamps refused so far.
    """

    def __init__(self, max_lead_s: float, warn_every_s: float = 1.0) -> None:
        if not max_lead_s > 0:
            raise ValueError(f"max_lead_s must be > 0, got {max_lead_s}")
        self.max_lead_ns = round(max_lead_s * 1e9)
        self.warn_every_s = warn_every_s
        self.refused = 0
        self._warned_s: float | None = None

    def ahead_s(self, stamp_ns: int, now_ns: int) -> float | None:
        """None when ``stamp_ns`` may be used; else how far ahead of ``now_ns`` it is [s]
        (counted as refused)."""
        lead = stamp_ns - now_ns
        if lead <= self.max_lead_ns:
            return None
        self.refused += 1
        return lead * 1e-9

    def warn_due(self, monotonic_s: float) -> bool:
        """A refusal is said on the first and then at most every ``warn_every_s``."""
        if self._warned_s is not None and monotonic_s - self._warned_s < self.warn_every_s:
            return False
        self._warned_s = monotonic_s
        return True
