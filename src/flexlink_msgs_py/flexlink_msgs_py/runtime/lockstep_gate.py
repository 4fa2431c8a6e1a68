"""Holding a lockstep answer until every subscriber of the output topic is matched.

In lockstep each node answers each input once; an answer published before a late
subscriber (the recorder, the next node) has matched would be lost to it for good, and
DDS discovery sometimes takes ~2.7 s here. The gate holds the latest pending call and
polls on the steady clock: on sim time a timer would wait for /clock, which waits for
the answer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.timer import Timer

__all__ = ["MatchGate"]


class MatchGate:
    """Runs calls once every publisher has its required matched subscriptions.

    Args:
        needs: (publisher, count) pairs; a count of 0 needs nothing.
    """

    def __init__(self, node: Node, needs: list[tuple[Publisher[Any], int]]):
        self._node = node
        self._needs = [(pub, n) for pub, n in needs if n > 0]
        self.pending: tuple[Callable[..., None], tuple[Any, ...]] | None = None
        self._timer: Timer | None = None
        self._clock = Clock(clock_type=ClockType.STEADY_TIME)

    @property
    def open(self) -> bool:
        return all(pub.get_subscription_count() >= n for pub, n in self._needs)

    def call(self, fn: Callable[..., None], *args: Any) -> None:
        if not self._needs or self.open:
            self._needs = []  # matched once: from now on at once
            fn(*args)
            return
        self.pending = (fn, args)
        if self._timer is None:
            self._timer = self._node.create_timer(0.01, self._poll, clock=self._clock)

    def _poll(self) -> None:
        if not self.open:
            return
        self._needs = []
        assert self._timer is not None
        self._timer.cancel()
        pending, self.pending = self.pending, None
        if pending is not None:
            fn, args = pending
            fn(*args)
