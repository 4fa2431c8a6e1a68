"""What the nodes of one loop hand each other: their messages, by a call, in order.

In the real-time host (:mod:`flexlink_control.suite.host`) the simulator, the estimator
and the controllers are ROS 2 nodes of one process, and one loop runs their steps. rclpy
has no intra-process transport (rclcpp's is C++ only), and a DDS hop costs ~200–270 µs of
Python per message on two cores (docs/performance.md). So a hosted node does not
subscribe, over DDS, to what another hosted node publishes: it gives its handler to
:meth:`Hosting.subscribe`, and it publishes through :meth:`Hosting.publish`, which
queues the message. :meth:`Hosting.drain` hands each queued message, in the order of
publication, to the handlers of its topic (the same bytes a subscription would have
delivered, to the node's own callback), which may publish in turn; then it publishes
everything on DDS for everybody else: the recorder, rviz, Foxglove, outside nodes. So
the tick's command is computed before any of the tick's messages goes out.

Nothing else is re-done here: no queue between threads, no QoS, no discovery. Messages
between hosted nodes are delivered exactly once, in order (the lockstep's guarantee), and
a lifecycle publisher that is not active delivers nothing, as it publishes nothing.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

__all__ = ["Handler", "Hosting"]

#: a hosted subscriber's callback: the message (bytes for the raw topics) and the
#: publishing node's fully qualified name
Handler = Callable[[Any, str], None]


class Hosting:
    """The deliveries between the nodes of one host (see the module docstring).

    Attributes:
        stage_s: seconds spent in each subscriber's handlers (by owner) and in publishing
            (``"publish"``) since the last :meth:`take_stages`.
        publish_failures: messages the middleware refused (a reliable writer whose history
            stayed full for its blocking time), dropped.
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self._clock = clock
        self._handlers: dict[str, list[tuple[str, Handler]]] = {}
        self._queue: deque[tuple[Any, Any, str]] = deque()
        self._out: list[tuple[Any, Any]] = []
        self.members: set[str] = set()
        self.stage_s: dict[str, float] = {}
        self.publish_failures = 0
        self.last_failure = ""

    # -- the graph --------------------------------------------------------------------
    def join(self, node_name: str) -> None:
        """``node_name`` (fully qualified) is a node of this host."""
        self.members.add(node_name)

    def subscribe(self, topic: str, owner: str, handler: Handler) -> Callable[[], None]:
        """Hand every message published on ``topic`` (the resolved name) by a hosted node to
        ``handler``; returns the call that undoes it."""
        entry = (owner, handler)
        self._handlers.setdefault(topic, []).append(entry)

        def unsubscribe() -> None:
            entries = self._handlers.get(topic, [])
            if entry in entries:
                entries.remove(entry)

        return unsubscribe

    def subscribed(self, topic: str) -> bool:
        return bool(self._handlers.get(topic))

    # -- messages ---------------------------------------------------------------------
    def publisher(self, sender: str) -> Callable[[Any, Any], None]:
        """The ``publish(publisher, message)`` a hosted node calls instead of
        ``publisher.publish(message)``."""

        def publish(pub: Any, msg: Any) -> None:
            self.publish(pub, msg, sender)

        return publish

    def publish(self, pub: Any, msg: Any, sender: str) -> None:
        """Queue ``msg`` for ``pub`` (an rclpy publisher; a lifecycle publisher that is not
        active drops it, as its ``publish`` would)."""
        if not getattr(pub, "is_activated", True):
            return
        self._queue.append((pub, msg, sender))

    @property
    def pending(self) -> bool:
        return bool(self._queue)

    def drain(self, barriers: Iterable[str] = ()) -> bool:
        """Deliver the queued messages (and what their handlers publish) to the hosted
        subscribers, until the queue is empty or a message on one of ``barriers`` (topics)
        has been delivered; then publish them all on DDS. Returns True if it stopped at a
        barrier with messages still queued (lockstep: the next step is out)."""
        stop = frozenset(barriers)
        clock, stages = self._clock, self.stage_s
        queue, out = self._queue, self._out
        while queue:
            pub, msg, sender = queue.popleft()
            out.append((pub, msg))
            topic = pub.topic_name
            for owner, handler in self._handlers.get(topic, ()):
                started = clock()
                handler(msg, sender)
                stages[owner] = stages.get(owner, 0.0) + clock() - started
            if topic in stop:
                break
        self.flush()
        return bool(queue)

    def flush(self) -> None:
        """Publish on DDS what was delivered."""
        if not self._out:
            return
        started = self._clock()
        out, self._out = self._out, []
        for pub, msg in out:
            try:
                pub.publish(msg)
            except _rclpy.RCLError as exc:
                self.publish_failures += 1
                self.last_failure = f"{pub.topic_name}: {exc}"
        self.stage_s["publish"] = self.stage_s.get("publish", 0.0) + self._clock() - started

    def take_stages(self) -> dict[str, float]:
        """:attr:`stage_s`, then restart it."""
        stages, self.stage_s = self.stage_s, {}
        return stages
