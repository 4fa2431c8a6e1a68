"""Who answers which state stamp when controllers are switched (pure: no ROS import).

Each controller keeps its status latched on ``controller_handoff``: active or inactive,
and the last state stamp it answered. :class:`HandoverLedger` is one controller's book
of its own answers and its peers' statuses:

* A controller activated while a peer still says "active" waits for that peer's
  "inactive" (:meth:`HandoverLedger.activate` returns True), and then answers only the
  stamps after the last one any peer answered (:meth:`HandoverLedger.floor`). So a switch
  never answers a step twice nor skips one, whatever the order in which the messages
  arrive.
* A peer reporting an answer to a stamp this controller answered too, while both were
  active, is a double answer: counted, for a diagnostic.
* After a jump of the clock the old stamps mean nothing: :meth:`HandoverLedger.forget`.
"""

from __future__ import annotations

import dataclasses

from flexlink_msgs_py.codec.handoff_status import ControllerStatus

__all__ = ["HandoverLedger"]


class HandoverLedger:
    """One controller's answers and its peers' latched statuses (stamps in ns)."""

    def __init__(self, name: str, controller: str = ""):
        self.name = name
        self.controller = controller  # the plugin's name, latched with the status
        self.active = False
        self.awaiting_handoff = False  # active, holding until the active peer says it stopped
        self.last_answered: int | None = None
        self.first_answer: int | None = None  # the first stamp answered since activation
        self.peers: dict[str, ControllerStatus] = {}
        self.activations = 0
        self.double_answers = 0

    @property
    def counters(self) -> dict[str, int]:
        """Activations and double answers, by name (for ``/diagnostics``)."""
        return {"activations": self.activations, "double_answers": self.double_answers}

    # -- the floor --------------------------------------------------------------------
    @property
    def handoff_stamp(self) -> int | None:
        """The last stamp any peer answered (from their latched statuses)."""
        answered = [st.last_answered_ns for st in self.peers.values() if st.last_answered_ns >= 0]
        return max(answered) if answered else None

    def floor(self) -> int:
        """Stamps up to this one are answered (by us or by the controller before us)."""
        known = [s for s in (self.last_answered, self.handoff_stamp) if s is not None]
        return max(known) if known else -1

    def unanswered(self, stamp: int) -> bool:
        return stamp > self.floor()

    def may_answer(self, stamp: int) -> bool:
        """Active, not waiting for a peer to stop, and nobody answered ``stamp`` yet."""
        return self.active and not self.awaiting_handoff and self.unanswered(stamp)

    def others_active(self) -> list[str]:
        return sorted(name for name, st in self.peers.items() if st.active)

    # -- transitions ------------------------------------------------------------------
    def activate(self) -> bool:
        """Become active; True when a peer is still active and the answers must wait for
        its "inactive" (or a timeout: :meth:`start_answering`)."""
        self.active = True
        self.activations += 1
        self.first_answer = None
        self.awaiting_handoff = bool(self.others_active())
        return self.awaiting_handoff

    def start_answering(self) -> None:
        self.awaiting_handoff = False

    def deactivate(self) -> None:
        self.active = False
        self.awaiting_handoff = False

    def answered(self, stamp: int) -> None:
        self.last_answered = stamp
        if self.first_answer is None:
            self.first_answer = stamp

    def on_peer(self, status: ControllerStatus) -> tuple[bool, bool]:
        """A peer's status arrived: (it answered a stamp we answered too, the hand-over we
        waited for is complete). Our own status, echoed back, is ignored."""
        if status.name == self.name:
            return False, False
        self.peers[status.name] = status
        stamp = status.last_answered_ns
        double = self.active and self.first_answer is not None and stamp >= 0 and stamp >= self.first_answer
        if double:
            self.double_answers += 1
        complete = self.active and self.awaiting_handoff and not self.others_active()
        if complete:
            self.start_answering()
        return double, complete

    def forget(self) -> None:
        """Time jumped: our answers and the peers' answered stamps belong to the old time."""
        self.last_answered = None
        self.first_answer = None
        self.peers = {n: dataclasses.replace(st, last_answered_ns=-1) for n, st in self.peers.items()}

    def status(self) -> ControllerStatus:
        """What we latch on ``controller_handoff``."""
        last = self.last_answered if self.last_answered is not None else -1
        return ControllerStatus(self.name, self.active, last, self.controller)
