"""The simulator's command subscriptions, behind the claim (:mod:`flexlink_sim.simulation.command_claim`).

Each command's publisher is told by its GID (rclpy's message info,
:func:`flexlink_msgs_py.runtime.publishers.with_message_info`) and named by the graph
(:class:`~flexlink_msgs_py.runtime.publishers.PublisherDirectory`); the claim follows the
controllers' latched ``controller_handoff`` statuses. A command of the holder goes on to
the simulator (``on_command(topic, data, who)``, ``who`` the publisher's name, for the
count of what the simulator drops); a held one waits, the newest per publisher,
for the status that may make its node the holder: in real time at most :data:`GRACE_S`,
in lockstep until a status decides (a reliable, latched status always comes, and no step
is taken meanwhile: a simulator paused for 3 s got the new controller's "active" 2.6 s
after its first answer, and refused it twice with a wall-clock grace); a refused one
is counted per node and reported (a WARN on /diagnostics and in the log) naming the node
on its first refusal, and again at most every :data:`REPORT_EVERY_S` while it goes on. A
command without a publisher GID (a middleware that gives none) is applied and counted
(``unidentified_commands``): there is nothing to judge it by.

Whether the holder is still there is asked of the graph (:meth:`CommandGate.check_holder`:
the simulator calls it every second, when its watchdog trips and when a lockstep step goes
unanswered): the holder's command publisher, by the GID its commands came with (a holder
that has not commanded yet is not asked after). A holder that has left is said (a WARN
naming it) and loses the claim
(:meth:`~flexlink_sim.simulation.command_claim.CommandClaim.depart`). A SIGKILLed node
stays in the graph until its participant's lease runs out (Fast DDS: 20 s by default),
so its departure is said that much later; the watchdog has zeroed the torque long
before.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.exceptions import InvalidNamespaceException, InvalidNodeNameException
from rclpy.node import Node
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name

from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_msgs_py.runtime.publishers import PublisherDirectory, with_message_info
from flexlink_sim.simulation.command_claim import HANDOFF, CommandClaim, Verdict

__all__ = ["GRACE_S", "REPORT_EVERY_S", "UNIDENTIFIED", "CommandGate", "check_source"]

#: how long a held command waits for its node's "active" [s]: a hand-over's statuses
#: arrive within milliseconds of its commands
GRACE_S = 0.5
#: a node refused again is reported again at most this often [s]
REPORT_EVERY_S = 1.0
#: who sent a command whose publisher the middleware gave no GID for
UNIDENTIFIED = "an unidentified publisher"


def _unnamed(gid: bytes) -> str:
    """How a refusal names a publisher the graph has not named."""
    return f"an unnamed publisher (GID {gid.hex()})"


def check_source(name: str) -> str:
    """``name`` if it is a ``command_source``: '', ``handoff``, or a fully qualified node
    name (``/ns/node``).

    Raises:
        ParameterError: it is not (the reason from rclpy's validators)."""
    if name in ("", HANDOFF):
        return name
    namespace, _, node = name.rpartition("/")
    try:
        if not name.startswith("/"):
            raise InvalidNodeNameException(name, "must be fully qualified: start with '/'", 0)
        validate_namespace(namespace or "/")
        validate_node_name(node)
    except (InvalidNamespaceException, InvalidNodeNameException) as exc:
        reason = str(exc).splitlines()[0].rstrip(":")
        raise ParameterError(
            f"parameter 'command_source': {name!r} is not '', handoff or a node's full name: {reason}"
        ) from None
    return name


class CommandGate:
    """Subscribes ``command_topics`` (raw) and ``controller_handoff``; ``warn(message)``
    reports a refusal (the simulator's WARN diagnostic)."""

    def __init__(
        self,
        node: Node,
        command_topics: Sequence[str],
        source: str,
        on_command: Callable[[str, bytes, str], None],
        warn: Callable[[str], None],
        hosting: Hosting | None = None,
        pinned: PinnedInputs | None = None,
    ) -> None:
        self.node, self.on_command, self.warn = node, on_command, warn
        self.pinned = pinned
        self.command_topics = tuple(command_topics)
        self.claim = CommandClaim(check_source(source))
        self.directory = PublisherDirectory(node, retry_s=0.01)
        self._names: dict[bytes, str] = {}
        self._holder_gid: bytes | None = None  # the holder's GID, once one of its commands came
        self._holder_name = ""  # the node behind _holder_gid
        self._held: dict[bytes, tuple[str, bytes, float]] = {}  # gid → (topic, data, since)
        # held commands a newer one of the same publisher replaced, by gid: never applied,
        # and counted by the verdict its publisher finally gets (refused, or superseded)
        self._replaced: dict[bytes, int] = {}
        self.grace_s = math.inf if node.lockstep else GRACE_S  # type: ignore[attr-defined]
        self._reported: dict[str, float] = {}
        self.unidentified = 0  # commands whose publisher the middleware gave no GID for
        profile = qos.LOCKSTEP_QOS if node.lockstep else qos.COMMAND_QOS  # type: ignore[attr-defined]
        self.subscriptions = [
            node.create_subscription(
                topics.message_class(topics.TOPIC_TYPES[topic]),
                topic,
                with_message_info(partial(self.on_raw_command, topic)),
                profile,
                raw=True,
            )
            for topic in command_topics
        ]
        if hosting is not None:
            name = node.get_fully_qualified_name()
            for topic in command_topics:
                resolved = node.resolve_topic_name(topic)
                hosting.subscribe(resolved, name, partial(self.on_hosted_command, topic))
            handoff = node.resolve_topic_name(topics.CONTROLLER_HANDOFF)
            hosting.subscribe(handoff, name, lambda msg, _sender: self.on_handoff(msg))
        handoff_callback = (
            self.on_handoff
            if pinned is None
            else pinned.callback_with_sender(topics.CONTROLLER_HANDOFF, self.on_handoff)
        )
        node.create_subscription(
            DiagnosticStatus, topics.CONTROLLER_HANDOFF, handoff_callback, qos.HANDOFF_QOS
        )
        # runs only while a command is held: an idle 100 Hz timer woke the real-time loop
        self._hold_timer = node.create_timer(0.01, self.on_hold_timer)
        self._hold_timer.cancel()

    def on_hosted_command(self, topic: str, data: bytes, sender: str) -> None:
        """A command of a node of the same host, by a call (see the module docstring)."""
        key = b"hosted:" + sender.encode()
        self._names[key] = sender
        self._judge(topic, data, key, time.monotonic())

    def on_raw_command(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        gid = bytes((info.get("publisher_gid") or {}).get("data") or b"")
        if gid and gid == self._holder_gid:  # the steady state: one comparison
            self.on_command(topic, data, self._holder_name)
            return
        if not gid:
            self.unidentified += 1
            self.on_command(topic, data, UNIDENTIFIED)  # nothing to judge by: as without a claim
            return
        self._judge(topic, data, gid, time.monotonic())

    def _judge(self, topic: str, data: bytes, gid: bytes, since: float) -> None:
        who = self._names.get(gid)
        if who is None:
            who = self.directory.lookup(topic, gid.hex())
            if who is not None:
                self._names[gid] = who
        hosted_key = gid.startswith(b"hosted:")
        stamp = None
        if topic == topics.JOINT_COMMAND:
            try:
                stamp = cdr.leading_stamp_ns(data)
            except struct.error:
                stamp = None  # malformed: the simulator rejects it with the reason
        verdict = self.claim.judge(who, stamp)
        expired = verdict is Verdict.HOLD and time.monotonic() - since > self.grace_s
        earlier = 0
        if verdict is not Verdict.HOLD or expired:
            # a verdict: this one and every earlier one of its publisher still waiting, the one
            # held (the hold timer had not judged it again yet: a CI run lost one a topic,
            # 800 of 802) and those it replaced, are never applied and are counted with it
            held = self._held.pop(gid, None)
            earlier = self._replaced.pop(gid, 0) + int(held is not None and held[2] != since)
        if verdict is Verdict.ACCEPT:
            assert who is not None
            if who == self.claim.holder and not hosted_key:
                self._holder_gid, self._holder_name = gid, who
            if earlier:
                self.claim.supersede(who, earlier)  # its own newer one replaced them
            self.on_command(topic, data, who)
        elif verdict is Verdict.HOLD:
            if expired:
                self._refuse(topic, who or _unnamed(gid), 1 + earlier)
            else:
                older = self._held.get(gid)
                # every arrival counts, equal bytes too: a constant unstamped effort repeats
                # itself exactly (a CI run lost 50 of an unnamed intruder's 802 that way)
                if older is not None and older[2] != since:
                    self._replaced[gid] = self._replaced.get(gid, 0) + 1  # never applied: counted later
                self._held[gid] = (topic, data, since)
                if self._hold_timer.is_canceled():
                    self._hold_timer.reset()
        elif verdict is Verdict.SUPERSEDED:
            assert who is not None
            self.claim.supersede(who, 1 + earlier)
        else:
            assert who is not None
            self._refuse(topic, who, 1 + earlier)

    def _refuse(self, topic: str, who: str, count: int = 1) -> None:
        """Count ``count`` refused commands of ``who`` (a held one and those it replaced),
        and report them."""
        first = False
        for _ in range(count):
            first = self.claim.refuse(who) or first
        now = time.monotonic()
        if first or now - self._reported.get(who, -float("inf")) >= REPORT_EVERY_S:
            self._reported[who] = now
            holder = self.claim.holder or "nobody"
            count = self.claim.dropped[who]["refused"]
            text = (
                f"refused commands on {topic} from {who}: {count} so far; "
                f"the arm is commanded by {holder} ({self.claim.how})"
            )
            self.node.get_logger().warning(text)  # the terminal too, not only /diagnostics
            self.warn(text)

    def on_handoff(self, msg: DiagnosticStatus, sender: str | None = None) -> None:
        """A hand-over status; ``sender``: the suite controller it came from over DDS, when
        the inputs are pinned (None: by a call from the host, or not pinned)."""
        try:
            status = convert.read_controller_status(msg)
        except convert.ConversionError as exc:
            self.node.get_logger().warning(f"ignored a controller_handoff status: {exc}")
            return
        if sender is not None and status.name != sender and self.pinned is not None:
            # a suite controller may speak for itself only: a status for /ghost would move the
            # claim to a node that commands nothing (the watchdog's zero torque)
            self.pinned.refuse(topics.CONTROLLER_HANDOFF, f"{sender} (a status for {status.name})")
            return
        if self.claim.on_status(status):
            self._holder_gid = None
            self.node.get_logger().info(f"command claim: {status.name} (the hand-over)")
        self.on_hold_timer()

    def check_holder(self) -> bool:
        """Ask the graph whether the claim's holder is still there; if it has left, say so
        (a WARN) and let the claim go (see the module docstring). True if it had left."""
        holder = self.claim.holder
        # only a holder whose commands came, by the GID the graph listed then: a node's name
        # can lag its first message in discovery (seconds, loaded), and a holder taken for
        # gone that way would lose a claim its latched status never gives back. A hosted
        # holder (no GID) is a node of this process: it cannot leave without the simulator
        if holder is None or self.claim.absent or self._holder_gid is None:
            return False
        node = self.node
        gids = {
            bytes(info.endpoint_gid)
            for topic in self.command_topics
            for info in node.get_publishers_info_by_topic(node.resolve_topic_name(topic))
        }
        if self._holder_gid in gids:
            return False
        text = self.claim.depart()
        self._holder_gid, self._holder_name = None, ""
        node.get_logger().warning(text)
        self.warn(text)
        return True

    def on_hold_timer(self) -> None:
        """Judge the held commands again: a status or a name may have come."""
        for gid, (topic, data, since) in sorted(self._held.items(), key=lambda kv: kv[1][2]):
            self._held.pop(gid, None)
            self._judge(topic, data, gid, since)
        if not self._held:
            self._hold_timer.cancel()

    def finish(self) -> None:
        """The run is over: what is still held was never applied, and is counted refused."""
        for gid, (topic, _data, _since) in sorted(self._held.items(), key=lambda kv: kv[1][2]):
            self._refuse(topic, self._names.get(gid) or _unnamed(gid), 1 + self._replaced.pop(gid, 0))
        self._held.clear()
        self._hold_timer.cancel()

    def status(self) -> dict[str, Any]:
        """What the simulator's diagnostics add: the holder and the refusals."""
        claim = self.claim
        by_node = ", ".join(f"{who} {n}" for who, n in sorted(claim.refused.items()))
        return {
            "command_claim": claim.holder or "",
            "claim_holder_gone": claim.absent,  # a node named at launch has left the graph
            "refused_commands": claim.refused_total,
            "refused_by_node": by_node,
            "superseded_commands": claim.superseded,
            "dropped_by_node": claim.dropped_text(),
            "claim_moves": claim.moves,
            "claim_departures": claim.departures,
            "unidentified_commands": self.unidentified,
        }
