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

Nothing else is re-done here: no queue between threads, no discovery. Messages between
hosted nodes are delivered exactly once, in order (the lockstep's guarantee); a lifecycle
publisher that is not active delivers nothing, as it publishes nothing; and what a
transient-local publisher (a latched ``controller_handoff`` status) has said is handed to
a handler subscribed later, as DDS would. The host's process ignores its own endpoints
over DDS (:func:`flexlink_msgs_py.runtime.fastdds.profile`): without that, every hosted message would also
reach the hosted subscribers of outside messages (the simulator's command reader) a
second time, through the executor, and a reliable writer whose local reader the loop had
not yet read blocked the loop for good.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy

__all__ = ["MAX_BEHIND", "SUBSCRIBERS_REFRESH_S", "Handler", "Hosting"]

_LATCHED = DurabilityPolicy.TRANSIENT_LOCAL

#: batches the publishing thread may be behind before the loop waits for it
MAX_BEHIND = 256

#: how often [s] a publisher's DDS subscriber count is asked again: a message of a
#: volatile publisher nobody outside the host subscribes to is not sent (a transient-local
#: one always is). A subscriber matched since gets its messages at most this much later,
#: as if it had matched that much later; a lockstep start waits longer (2 s) for outside
#: subscribers.
SUBSCRIBERS_REFRESH_S = 0.1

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
        unsent: messages not sent on DDS: nobody outside the host subscribed to their topic
            (:data:`SUBSCRIBERS_REFRESH_S`).
    """

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self._clock = clock
        self._handlers: dict[str, list[tuple[str, Handler]]] = {}
        self._queue: deque[tuple[Any, Any, str]] = deque()
        self._replay: deque[tuple[Handler, Any, str]] = deque()  # latched, for a late handler
        self._latched: dict[tuple[str, str], Any] = {}  # (topic, sender) → its last message
        self._out: list[tuple[Any, Any]] = []
        self._names: dict[int, tuple[Any, str, bool]] = {}  # id(publisher) → (it, topic, latched)
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._batches: queue.Queue[list[tuple[Any, Any]] | None] = queue.Queue(MAX_BEHIND)
        self.members: set[str] = set()
        self.stage_s: dict[str, float] = {}
        self.publish_failures = 0
        self.unsent = 0  # messages nobody outside the host subscribed to: not sent
        self._matched: dict[int, tuple[Any, bool, float]] = {}  # id(publisher) → (it, sent?, asked at)
        self.last_failure = ""

    # -- the graph --------------------------------------------------------------------
    def join(self, node_name: str) -> None:
        """``node_name`` (fully qualified) is a node of this host."""
        self.members.add(node_name)

    def subscribe(self, topic: str, owner: str, handler: Handler) -> Callable[[], None]:
        """Hand every message published on ``topic`` (the resolved name) by a hosted node to
        ``handler``, first the last one of each transient-local publisher of it (at the
        next :meth:`drain`); returns the call that undoes it."""
        entry = (owner, handler)
        self._handlers.setdefault(topic, []).append(entry)
        for (latched_topic, sender), msg in self._latched.items():
            if latched_topic == topic:
                self._replay.append((handler, msg, sender))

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
        return bool(self._queue or self._replay)

    def drain(self, barriers: Iterable[str] = ()) -> bool:
        """Deliver the queued messages (and what their handlers publish) to the hosted
        subscribers, until the queue is empty or a message on one of ``barriers`` (topics)
        has been delivered; then publish them all on DDS. Returns True if it stopped at a
        barrier with messages still queued (lockstep: the next step is out)."""
        stop = frozenset(barriers)
        clock, stages = self._clock, self.stage_s
        pending, out = self._queue, self._out
        while self._replay:
            handler, msg, sender = self._replay.popleft()
            handler(msg, sender)
        names = self._names
        while pending:
            pub, msg, sender = pending.popleft()
            out.append((pub, msg))
            known = names.get(id(pub))
            if known is None or known[0] is not pub:  # rclpy asks rcl for it each time: ~3 µs
                known = names[id(pub)] = (pub, pub.topic_name, pub.qos_profile.durability == _LATCHED)
            _, topic, latched = known
            if latched:
                self._latched[(topic, sender)] = msg
            for owner, handler in self._handlers.get(topic, ()):
                started = clock()
                handler(msg, sender)
                stages[owner] = stages.get(owner, 0.0) + clock() - started
            if topic in stop:
                break
        self.flush()
        return bool(pending)

    def flush(self) -> None:
        """Publish on DDS what was delivered: here, or hand it to the publishing thread
        (:meth:`start_thread`), which it waits for only when that is :data:`MAX_BEHIND`
        batches behind (a reliable subscriber not keeping up holds the loop back, as a
        reliable writer would)."""
        if not self._out:
            return
        started = self._clock()
        out, self._out = self._out, []
        if self._error is not None:  # the publishing thread failed: a bug, raised here
            error, self._error = self._error, None
            raise error
        if self._thread is not None:
            self._batches.put(out)
        else:
            self._send(out)
        self.stage_s["publish"] = self.stage_s.get("publish", 0.0) + self._clock() - started

    def _send(self, out: list[tuple[Any, Any]]) -> None:
        # Publisher.publish, not the publisher's own: a lifecycle publisher was active when
        # its message was queued (publish), and a switch may have deactivated it since,
        # between two ticks; its own publish would drop the message (a CI run's bag lacked
        # the old controller's last answer, which the simulator had applied)
        send, matched = Publisher.publish, self._matched
        now = time.monotonic()
        for pub, msg in out:
            known = matched.get(id(pub))
            if known is None or known[0] is not pub or now - known[2] > SUBSCRIBERS_REFRESH_S:
                latched = self._names[id(pub)][2]  # drain() named every publisher it delivered
                known = matched[id(pub)] = (pub, latched or pub.get_subscription_count() > 0, now)
            if not known[1]:  # nobody over DDS (a hosted recorder got it by the call)
                self.unsent += 1
                continue
            try:
                send(pub, msg)
            except _rclpy.RCLError as exc:
                self.publish_failures += 1
                self.last_failure = f"{pub.topic_name}: {exc}"

    # -- the publishing thread -----------------------------------------------------------
    def start_thread(self) -> None:
        """Publish from a thread of its own from now on: the loop only queues the batch
        (rclpy releases the GIL while rcl and Fast DDS write)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._publishing, name="flexlink_publish", daemon=True)
            self._thread.start()

    def _publishing(self) -> None:
        while True:
            out = self._batches.get()
            try:
                if out is None:
                    return
                self._send(out)
            except BaseException as exc:  # handed to the loop: raised at its next flush
                self._error = exc
                return
            finally:
                self._batches.task_done()

    def published(self) -> None:
        """Wait until the publishing thread has sent everything handed to it."""
        if self._thread is not None and self._thread.is_alive():
            self._batches.join()

    def stop_thread(self) -> None:
        """Send what is queued, then end the publishing thread (raising what failed in it)."""
        if self._thread is not None:
            if self._thread.is_alive():
                self._batches.put(None)
            self._thread.join()
            self._thread = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def take_stages(self) -> dict[str, float]:
        """:attr:`stage_s`, then restart it."""
        stages, self.stage_s = self.stage_s, {}
        return stages
