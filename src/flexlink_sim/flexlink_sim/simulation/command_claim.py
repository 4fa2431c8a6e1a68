"""Who may command the arm: the claim on the command topics (pure: no ROS import).

The robot side (the simulator) applies commands only from the node that holds the claim,
as ros2_control lets one controller claim a command interface:

* an outside controller **named at launch** (``command_source: /ns/node``) holds it for
  good;
* otherwise the **active controller of the hand-over** (its latched ``controller_handoff``
  status, :class:`~flexlink_msgs_py.codec.handoff_status.ControllerStatus`): the claim moves when
  another controller says "active", and only then, so a switch moves it. With
  ``command_source: handoff`` (what launch.py sets for its own controllers) only so: a
  command before any controller said "active" is held, and a lockstep run does not
  start before one has (:attr:`CommandClaim.ready`);
* with ``command_source: ''`` and no hand-over (a controller outside it, not named), the
  first node that commands claims it; a hand-over controller saying "active" later
  takes it over.

A command from another node is judged (:meth:`CommandClaim.judge`):

* a hand-over peer that is not active yet may be the next holder whose "active" is
  still on its way (statuses and commands travel on different topics): **held**
  (:attr:`Verdict.HOLD`) until its status comes, for at most the grace time the caller
  keeps it;
* the previous holder's answers to stamps up to the last one it says it answered are
  its own, legitimately late: **accepted** (a lockstep switch loses no step whatever
  the order of arrival; while its "inactive" has not come, they are held for it); its
  later ones are **superseded**: refused, counted, not an intruder;
* anyone else: **refused**, counted per node (:attr:`CommandClaim.refused`).

When the holder leaves the graph (:meth:`CommandClaim.depart`: its command publisher is
gone, a node that exited or whose participant's lease ran out), nobody holds the claim:
the arm gets the watchdog's zero torque until a controller of the hand-over says
"active" (``handoff``) or, with ``command_source: ''``, until the next node commands. A
node named at launch keeps the claim (nobody else may take it) and takes it up again when
it is back. Before, a holder that had exited kept the claim for good: every later
command of anyone was refused.

Every command that is not applied is counted per publisher and reason
(:meth:`CommandClaim.drop`, :attr:`CommandClaim.dropped`): the claim's verdicts here,
and what the simulator drops of the holder's own (stale, expired, malformed).
"""

from __future__ import annotations

import enum

from flexlink_msgs_py.codec.handoff_status import ControllerStatus

__all__ = ["HANDOFF", "CommandClaim", "Verdict"]

#: ``command_source`` for a suite whose controllers take part in the hand-over
HANDOFF = "handoff"


class Verdict(enum.Enum):
    ACCEPT = "accept"
    HOLD = "hold"  # a peer whose claim may be on its way, or a publisher not yet named
    SUPERSEDED = "superseded"  # the previous holder, past its last answer
    REFUSE = "refuse"


class CommandClaim:
    """The claim and its book: who holds it, how it got it, who was refused how often."""

    def __init__(self, source: str = "") -> None:
        self.handoff_only = source == HANDOFF
        self.named = "" if self.handoff_only else source
        self.holder: str | None = self.named or None
        self.how = "named at launch" if self.named else ""
        self.peers: dict[str, ControllerStatus] = {}  # the hand-over's nodes: latest status
        self.former: set[str] = set()  # nodes that held the claim before
        self.moves = 0
        #: publisher → reason → commands not applied (refusals and supersessions among them)
        self.dropped: dict[str, dict[str, int]] = {}
        self.departures = 0  # holders that left the graph holding the claim
        self.absent = False  # a node named at launch has left the graph (until it commands)

    def on_status(self, status: ControllerStatus) -> bool:
        """A hand-over status; True if the claim moved to its node."""
        self.peers[status.name] = status
        if self.named or not status.active or status.name == self.holder:
            return False
        if self.holder is not None:
            self.former.add(self.holder)
            self.moves += 1
        self.holder, self.how = status.name, "the active controller of the hand-over"
        self.former.discard(status.name)
        return True

    def judge(self, node: str | None, stamp_ns: int | None = None) -> Verdict:
        """The verdict on one command from ``node`` (None: the graph has not named its
        publisher yet) answering the state stamped ``stamp_ns`` (None: unstamped)."""
        if node is None:
            return Verdict.HOLD
        if node == self.holder:
            self.absent = False
            return Verdict.ACCEPT
        if self.holder is None:  # nobody claimed: the first to command does, unless it is
            if self.handoff_only:  # the hand-over's to give: its "active" may be on its way
                return Verdict.HOLD
            self.holder, self.how = node, "the first node to command"
            return Verdict.ACCEPT
        if self.named:
            return Verdict.REFUSE
        peer = self.peers.get(node)
        if node in self.former:
            if peer is not None and peer.active:
                return Verdict.HOLD  # its "inactive", with its last answer, is on its way
            if peer is not None and stamp_ns is not None and stamp_ns <= peer.last_answered_ns:
                return Verdict.ACCEPT  # an answer it gave before it handed over, arrived late
            return Verdict.SUPERSEDED
        if peer is not None and not peer.active:
            return Verdict.HOLD  # its "active" may be on its way
        return Verdict.REFUSE

    @property
    def ready(self) -> bool:
        """Someone may command: false only while a hand-over suite has no active controller."""
        return self.holder is not None or not self.handoff_only

    def depart(self) -> str:
        """The holder's publisher has left the graph: what became of the claim, as a
        sentence (the caller says it). A node named at launch keeps it; otherwise nobody
        holds it, and the departed node's last status is forgotten (a restarted node
        under its name takes the claim again with its own "active")."""
        holder = self.holder
        assert holder is not None, "depart() without a holder"
        self.departures += 1
        if self.named:
            self.absent = True
            return (
                f"the claim holder {holder} has left the graph; it keeps the claim (named at launch): "
                "zero torque (the watchdog) until it commands again"
            )
        self.peers.pop(holder, None)
        self.former.discard(holder)
        self.holder, self.how = None, ""
        then = (
            "until a controller of the hand-over says active"
            if self.handoff_only
            else "until a controller says active or the next node commands"
        )
        return (
            f"the claim holder {holder} has left the graph; nobody holds the claim: "
            f"zero torque (the watchdog) {then}"
        )

    def refuse(self, node: str) -> bool:
        """Count a refused command of ``node``; True for its first."""
        self.drop(node, "refused")
        return self.dropped[node]["refused"] == 1

    def supersede(self, node: str, count: int = 1) -> None:
        """Count ``count`` commands of ``node``, the previous holder, past its last answer."""
        self.drop(node, "superseded", count)

    @property
    def refused(self) -> dict[str, int]:
        """Node → its commands refused (no claim): from :attr:`dropped`."""
        return {node: r["refused"] for node, r in self.dropped.items() if "refused" in r}

    @property
    def superseded(self) -> int:
        """Commands of previous holders past their last answer: from :attr:`dropped`."""
        return sum(r.get("superseded", 0) for r in self.dropped.values())

    def drop(self, node: str, reason: str, count: int = 1) -> None:
        """Count ``count`` commands of ``node`` not applied, for ``reason``."""
        reasons = self.dropped.setdefault(node, {})
        reasons[reason] = reasons.get(reason, 0) + count

    def dropped_text(self) -> str:
        """``/a refused 3, /b stale 1 superseded 2``: :attr:`dropped`, sorted."""
        return ", ".join(
            f"{node} " + " ".join(f"{reason} {n}" for reason, n in sorted(reasons.items()))
            for node, reasons in sorted(self.dropped.items())
        )

    @property
    def refused_total(self) -> int:
        return sum(self.refused.values())
