"""Lockstep start-up: no sample may be published before its subscribers can take it.

In lockstep each node answers each input once; an answer published before a late
subscriber (the recorder, the next node) has matched would be lost to it for good, and
DDS discovery sometimes takes ~2.7 s here. Matching has two sides, and both count:

- :class:`MatchGate`, on the writer's side: holds the latest pending call until the
  publisher sees its subscribers.
- :class:`ReadyAnnouncer` and :class:`ReadyCollector`, on the reader's side. A writer
  can see a reader before that reader has matched the writer. Fast DDS's volatile reader
  then drops the sample, and does not ask for it again once it matches. (Measured: a suite
  split across two launchers stalled at step 0 in 4 of 8 runs. The controller's
  subscription saw the estimator's publisher, and the estimate was on the bag, but the
  controller never got it.) So each consumer announces on ``lockstep_ready``, latched,
  once its own subscriptions see their publishers. The simulator takes step 0 only when
  every consumer has announced.

Everything polls on the steady clock: on sim time a timer would wait for /clock, which
waits for the answer.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher

from . import qos, topics
from .ros_parameters import ParameterError, declare

__all__ = ["MatchGate", "ReadyAnnouncer", "ReadyCollector", "declare_ready_announcer", "parse_counts"]


def parse_counts(parameter: str, entries: object, allowed: Iterable[str] | None = None) -> dict[str, int]:
    """Parse ``["joint_states=2", "/clock=1"]`` (``""`` entries are skipped) into counts.

    Raises:
        ValueError: not a list of strings, an entry not ``topic=count``, or a topic not in
            ``allowed``; the message names ``parameter``.
    """
    if not isinstance(entries, list):
        raise ValueError(f"parameter {parameter!r} must be a list of strings, got {entries!r}")
    known = set(allowed) if allowed is not None else None
    counts: dict[str, int] = {}
    for entry in entries:
        if entry == "":
            continue
        topic, sep, count = str(entry).partition("=")
        if not sep or not topic or not count.isdigit() or (known is not None and topic not in known):
            where = f" for one of {', '.join(sorted(known))}" if known is not None else ""
            raise ValueError(f"parameter {parameter!r}: {entry!r} is not 'topic=count'{where}")
        counts[topic] = int(count)
    return counts


class ReadyAnnouncer:
    """Says, once, on ``lockstep_ready`` that ``node``'s subscriptions see their publishers.

    Args:
        inputs: topic → how many publishers every subscription of ``node`` on that topic
            must see. Subscriptions made later (a managed node's, on configure) count too.
            Empty: this node takes no part, and nothing is created.
    """

    def __init__(self, node: Node, inputs: dict[str, int]):
        self._node = node
        self._inputs = {node.resolve_topic_name(t): n for t, n in inputs.items()}
        self.announced = False
        self._timer = None
        if not inputs:
            return
        self._pub = node.create_publisher(DiagnosticStatus, topics.LOCKSTEP_READY, qos.HANDOFF_QOS)
        self._timer = node.create_timer(0.01, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def missing(self) -> list[str]:
        """The inputs not matched yet, as ``topic (seen/needed)``."""
        seen: dict[str, list[int]] = {}
        for sub in self._node.subscriptions:
            seen.setdefault(sub.topic_name, []).append(sub.get_publisher_count())
        out = []
        for topic, need in self._inputs.items():
            counts = seen.get(topic, [0])
            if min(counts) < need:
                out.append(f"{topic} ({min(counts)}/{need})")
        return out

    def _poll(self) -> None:
        if self.missing():
            return
        assert self._timer is not None
        self._timer.cancel()
        self._pub.publish(DiagnosticStatus(name=self._node.get_fully_qualified_name(), message="ready"))
        self.announced = True


def declare_ready_announcer(node: Node, lockstep: bool) -> ReadyAnnouncer:
    """Declare the consumer's ``lockstep_inputs`` parameter and announce by it (lockstep only).

    Raises:
        ParameterError: ``lockstep_inputs`` is not a list of ``topic=count``.
    """
    entries = declare(
        node,
        "lockstep_inputs",
        [""],
        "lockstep: 'topic=count' publishers each subscribed topic must see before this node "
        "announces on lockstep_ready (launch.py sets it; empty: no announcement)",
    )
    try:
        inputs = parse_counts("lockstep_inputs", entries)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    return ReadyAnnouncer(node, inputs if lockstep else {})


class ReadyCollector:
    """Collects the ``lockstep_ready`` announcements (the simulator's side); ``expected``
    of 0 needs none."""

    def __init__(self, node: Node, expected: int):
        self.expected = expected
        self.ready: set[str] = set()
        if expected:
            node.create_subscription(DiagnosticStatus, topics.LOCKSTEP_READY, self._on_ready, qos.HANDOFF_QOS)

    @property
    def complete(self) -> bool:
        return len(self.ready) >= self.expected

    def _on_ready(self, msg: DiagnosticStatus) -> None:
        self.ready.add(msg.name)


class MatchGate:
    """Runs calls once every publisher has its required matched subscriptions.

    Args:
        needs: (publisher, count) pairs; a count of 0 needs nothing.
    """

    def __init__(self, node: Node, needs: list[tuple[Publisher[Any], int]]):
        self._node = node
        self._needs = [(pub, n) for pub, n in needs if n > 0]
        self.pending: tuple[Callable[..., None], tuple[Any, ...]] | None = None
        self._timer = None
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
