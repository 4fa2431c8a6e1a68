"""A node's pinned inputs over DDS: the rule of :mod:`flexlink_msgs_py.runtime.sources`
on rclpy's message info (the publisher's GID) and the graph (its node's name).

:meth:`PinnedInputs.callback` wraps a subscription's callback. A message of a pinned
publisher goes straight on (one set lookup). One whose publisher the graph does not name
yet is held, the newest per publisher, and judged again every 10 ms for at most
:data:`HOLD_S` (then refused as unnamed): in lockstep the simulator's step 0 may arrive
before its node's name, and dropping it would cost a re-send. A refused one is counted
per publisher and reported (a WARN through ``report`` and in the log) on its first and
then at most every :data:`REPORT_EVERY_S`. A message without a publisher GID (a
middleware that gives none) is taken and counted (``unidentified_inputs``): there is
nothing to judge it by. Messages a host hands its nodes by a call are not judged here:
they never crossed DDS.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection, Mapping
from typing import Any

from rclpy.node import Node

from flexlink_msgs_py.runtime.publishers import PublisherDirectory, with_message_info
from flexlink_msgs_py.runtime.sources import SourcePin, Verdict, describe_unnamed

__all__ = ["HOLD_S", "REPORT_EVERY_S", "PinnedInputs"]

#: how long a message of a publisher the graph does not name waits for its name [s]
HOLD_S = 1.0
#: a publisher refused again is reported again at most this often [s]
REPORT_EVERY_S = 1.0
#: how long the graph's list of a topic's publishers is reused [s]
_LISTED_S = 0.5


class PinnedInputs:
    """The pins of one node's inputs: ``sources`` maps each pinned topic to its source
    nodes (``input_sources``, parsed); ``report(text)`` says a refusal on the node's
    ``/diagnostics``."""

    def __init__(
        self, node: Node, sources: Mapping[str, Collection[str]], report: Callable[[str], None]
    ) -> None:
        self.node, self.report = node, report
        self.pins = {topic: SourcePin(topic, names) for topic, names in sources.items() if names}
        self.directory = PublisherDirectory(node, retry_s=0.01)
        self.unidentified = 0
        self._held: dict[tuple[str, bytes], tuple[Any, Callable[[Any], None], float]] = {}
        self._listed: dict[str, tuple[float, set[bytes]]] = {}
        self._reported: dict[str, float] = {}
        self._timer = node.create_timer(0.01, self.on_hold_timer)
        self._timer.cancel()

    def callback(self, topic: str, deliver: Callable[[Any], None]) -> Callable[..., None]:
        """The subscription callback for ``topic``: ``deliver(message)`` for each accepted
        message. For a topic without sources, ``deliver`` itself."""
        pin = self.pins.get(topic)
        if pin is None:
            return deliver

        def on_message(message: Any, info: dict[str, Any]) -> None:
            gid = bytes((info.get("publisher_gid") or {}).get("data") or b"")
            if pin.accepts(gid):
                deliver(message)
            elif not gid:
                self.unidentified += 1
                deliver(message)
            else:
                self._judge(pin, gid, message, deliver, time.monotonic())

        return with_message_info(on_message)

    def callback_with_sender(
        self, topic: str, deliver: Callable[[Any, str | None], None]
    ) -> Callable[..., None]:
        """As :meth:`callback`, with ``deliver(message, sender)``: the source node the
        message came from (None for a topic without sources, or a publisher without a GID),
        for a message that names its own sender (a hand-over status)."""
        pin = self.pins.get(topic)
        if pin is None:
            return lambda message: deliver(message, None)

        def on_message(message: Any, info: dict[str, Any]) -> None:
            gid = bytes((info.get("publisher_gid") or {}).get("data") or b"")
            if not gid:
                self.unidentified += 1
                deliver(message, None)
                return
            self._judge(pin, gid, message, lambda m: deliver(m, pin.name_of(gid)), time.monotonic())

        return with_message_info(on_message)

    def refuse(self, topic: str, who: str) -> None:
        """Count and report a message of ``topic`` the node refused after it was delivered
        (a hand-over status naming another node than its sender)."""
        pin = self.pins[topic]
        self._said(pin, who, pin.count_refused(who))

    def _judge(
        self, pin: SourcePin, gid: bytes, message: Any, deliver: Callable[[Any], None], since: float
    ) -> None:
        name = self.directory.lookup(pin.topic, gid.hex())
        changed = pin.changed_hands
        verdict = pin.judge(gid, name, lambda: self._graph(pin.topic))
        if verdict in (Verdict.ACCEPT, Verdict.PINNED):
            # its message held while it was unnamed is older: it goes first (delivered after
            # this one, a lockstep state went backwards and the estimator restarted)
            held = self._held.pop((pin.topic, gid), None)
            if held is not None:
                held[1](held[0])
        if verdict is Verdict.ACCEPT:
            deliver(message)
        elif verdict is Verdict.PINNED:
            # this name's own move only: another source pinned later is not a change of hands
            moved = pin.changed_hands > changed
            again = " (the name changed hands: its former publisher left the graph)" if moved else ""
            self.node.get_logger().info(f"input {pin.topic}: taken from {name} (GID {gid.hex()}){again}")
            deliver(message)
        elif verdict is Verdict.UNNAMED:
            if time.monotonic() - since > HOLD_S:
                who = describe_unnamed(gid)
                self._said(pin, who, pin.count_refused(who))
            else:
                self._held[(pin.topic, gid)] = (message, deliver, since)
                if self._timer.is_canceled():
                    self._timer.reset()
        else:
            assert pin.last_refused is not None
            self._said(pin, pin.last_refused, pin.refused[pin.last_refused] == 1)

    def _graph(self, topic: str) -> set[bytes]:
        """The GIDs of ``topic``'s publishers in the graph, asked at most every 0.5 s."""
        now = time.monotonic()
        asked = self._listed.get(topic)
        if asked is None or now - asked[0] > _LISTED_S:
            infos = self.node.get_publishers_info_by_topic(self.node.resolve_topic_name(topic))
            asked = (now, {bytes(info.endpoint_gid) for info in infos})
            self._listed[topic] = asked
        return asked[1]

    def _said(self, pin: SourcePin, who: str, first: bool) -> None:
        now = time.monotonic()
        if first or now - self._reported.get(who, -float("inf")) >= REPORT_EVERY_S:
            self._reported[who] = now
            text = (
                f"refused {pin.topic} from {who}: {pin.refused[who]} so far; taken only from "
                f"{', '.join(sorted(pin.sources))} (input_sources)"
            )
            self.node.get_logger().warning(text)
            self.report(text)

    def on_hold_timer(self) -> None:
        """Judge the held messages again: their publishers may be named now."""
        held, self._held = self._held, {}
        for (topic, gid), (message, deliver, since) in sorted(held.items(), key=lambda kv: kv[1][2]):
            self._judge(self.pins[topic], gid, message, deliver, since)
        if not self._held:
            self._timer.cancel()

    @property
    def refused(self) -> dict[str, int]:
        """Refused messages per publisher, over every pinned topic."""
        out: dict[str, int] = {}
        for pin in self.pins.values():
            for who, n in pin.refused.items():
                out[who] = out.get(who, 0) + n
        return out

    def status(self) -> dict[str, Any]:
        """What a node's diagnostics add: the refusals, per publisher."""
        refused = self.refused
        return {
            "refused_inputs": sum(refused.values()),
            "refused_inputs_by_node": ", ".join(f"{who} {n}" for who, n in sorted(refused.items())),
            "unidentified_inputs": self.unidentified,
        }
