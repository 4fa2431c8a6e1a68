"""The exact-time join of a node's inputs (pure: no ROS import).

A node that needs several inputs of one instant (the estimator's joint and strain
measurements, a controller's state and strain) gets them as separate messages with the
same header stamp, in any order. :class:`StampJoin` keeps each kind's pending halves by
stamp and hands over the whole set once every kind of one stamp has come; older pending
halves are then dropped, since their other halves cannot come any more in order. A half
whose partners never come is dropped once ``max_pending`` newer ones of its kind wait
(counted in :attr:`StampJoin.dropped`), so a lost message never holds memory for ever.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Generic, TypeVar

__all__ = ["StampJoin"]

T = TypeVar("T")


class StampJoin(Generic[T]):
    """Join items of ``kinds`` by their integer stamp [ns].

    Args:
        kinds: the inputs that make a complete set, e.g. ``("joints", "strain")``; with one
            kind every item is complete at once.
        max_pending: pending items kept per kind.
    """

    def __init__(self, kinds: Sequence[str], max_pending: int):
        if not kinds or max_pending < 1:
            raise ValueError(f"need at least one kind and max_pending >= 1, got {kinds!r}, {max_pending}")
        self.kinds = tuple(kinds)
        self.max_pending = max_pending
        self.dropped = 0
        self._pending: dict[str, dict[int, T]] = {kind: {} for kind in self.kinds}
        self._single = len(self.kinds) == 1

    def offer(self, kind: str, stamp: int, item: T) -> dict[str, T] | None:
        """Add one input; the complete set of ``stamp`` by kind once all its kinds are in,
        else None. A stamp may complete again later (a lockstep re-send)."""
        if self._single:  # nothing to wait for (the hot path of most nodes)
            return {kind: item}
        pending = self._pending[kind]
        pending[stamp] = item
        if len(pending) > self.max_pending:  # the other half of the oldest never came
            del pending[min(pending)]
            self.dropped += 1
        for k in self.kinds:
            if stamp not in self._pending[k]:
                return None
        joined = {k: self._pending[k][stamp] for k in self.kinds}
        for k in self.kinds:
            waiting = self._pending[k]
            for old in [s for s in waiting if s <= stamp]:
                del waiting[old]
        return joined

    def drop_far_from(self, stamp: int, window: int) -> int:
        """Forget items more than ``window`` ns away from ``stamp`` (after time jumped they
        belong to the old timeline and would pair with a new half); returns how many."""
        dropped = 0
        for kind in self.kinds:
            far = [s for s in self._pending[kind] if abs(s - stamp) > window]
            for s in far:
                del self._pending[kind][s]
            dropped += len(far)
        self.dropped += dropped
        return dropped

    def clear(self) -> None:
        for kind in self.kinds:
            self._pending[kind].clear()

    def pending(self, kind: str, stamp: int) -> bool:
        """An item of ``kind`` waits for its partners at ``stamp``."""
        return stamp in self._pending[kind]

    def pending_stamps(self, kind: str) -> list[int]:
        return sorted(self._pending[kind])

    def __len__(self) -> int:
        """Pending items over every kind."""
        return sum(len(p) for p in self._pending.values())
