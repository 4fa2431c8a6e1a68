"""Which publishers a node takes an input from: each input pinned to the nodes the suite's
topology says publish it (pure: no ROS import; the node side is
:class:`flexlink_msgs_py.runtime.pinning.PinnedInputs`).

DDS here cannot authenticate anyone (docs/security.md), so anyone on the domain may
publish on ``joint_states`` or ``controller_handoff``. A fake state stream with stamps just
ahead of the real ones made the legitimate controller apply ~1,180 steps of torque computed
on the attacker's state. So a node launched as part of a suite is told, per input topic,
the fully qualified names of the nodes that publish it (``input_sources``, set by
``scripts/launch.py`` from the topology), and :class:`SourcePin` judges each message by
its publisher:

* a publisher whose GID is pinned for the topic: **accepted** (the steady state: one set
  lookup);
* a publisher the graph does not name yet (discovery of its node's name can lag its first
  message): **unnamed**, for the caller to hold and judge again once it is named;
* a publisher named as one of the sources: its GID is **pinned** and accepted, if no other
  GID is pinned for that name or the one pinned has left the graph (the node restarted);
  otherwise it is a second publisher under a name already taken, and refused;
* anyone else: **refused**, counted per publisher (by name, or by GID when unnamed).

A topic without sources is taken from anyone: a node run by hand (``ros2 run``) keeps the
open behaviour of a ROS node. Names can be taken by anyone who starts a node under them;
what the pin adds is that the first publisher of a name keeps it while it lives, and a
name that changes hands is said.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Collection, Iterable, Mapping

from flexlink_msgs_py.parameters.table import Param, ParameterError

__all__ = ["INPUT_SOURCES", "SourcePin", "Verdict", "describe_unnamed", "parse_sources", "sources_text"]

#: the parameter, the same in every node whose inputs are pinned
INPUT_SOURCES = Param(
    "input_sources",
    "str_list",
    ("",),
    "'topic=/ns/node' entries: each listed input topic is taken only from those nodes' "
    "publishers (pinned by GID), any other is refused and counted (refused_inputs); a "
    "topic not listed is taken from anyone (scripts/launch.py sets them from the suite's "
    "topology; empty for a node run by hand)",
)


class Verdict(enum.Enum):
    ACCEPT = "accept"
    PINNED = "pinned"  # accepted, and its GID newly pinned for its name: worth a log line
    UNNAMED = "unnamed"  # the graph does not name the publisher yet: hold and ask again
    REFUSE = "refuse"


def describe_unnamed(gid: bytes) -> str:
    """How a refusal names a publisher the graph has not named."""
    return f"an unnamed publisher (GID {gid.hex()})"


def parse_sources(entries: Iterable[str], allowed: Iterable[str]) -> dict[str, frozenset[str]]:
    """Parse ``["joint_states=/simulator", "state_estimate=/ns/estimator"]``
    (``input_sources``) into the source nodes per topic; only topics of ``allowed`` (the
    node's own inputs), names fully qualified, empty entries skipped.

    Raises:
        ParameterError: an entry that is not ``topic=/ns/node`` for an allowed topic."""
    known = set(allowed)
    out: dict[str, set[str]] = {}
    for entry in entries:
        if entry == "":
            continue
        topic, sep, node = entry.partition("=")
        if not sep or topic not in known or not node.startswith("/") or node.endswith("/"):
            raise ParameterError(
                f"parameter 'input_sources': {entry!r} is not 'topic=/ns/node' for one of "
                f"{', '.join(sorted(known))}"
            )
        out.setdefault(topic, set()).add(node)
    return {topic: frozenset(nodes) for topic, nodes in out.items()}


def sources_text(sources: Mapping[str, Collection[str]]) -> list[str]:
    """The ``input_sources`` entries of ``sources`` (topic → node names), sorted."""
    return [f"{topic}={node}" for topic in sorted(sources) for node in sorted(sources[topic])]


class SourcePin:
    """The rule for one input topic.

    Attributes:
        topic: the input topic (as the node names it).
        sources: the fully qualified names of the nodes it is taken from; empty: anyone.
        pinned: name → the GID taken from it.
        refused: publisher (its name, or :func:`describe_unnamed`) → messages refused.
        changed_hands: how often a source's name moved to a new GID (a restart).
        last_refused: who the latest refusal was counted for.
    """

    def __init__(self, topic: str, sources: Collection[str]) -> None:
        self.topic = topic
        self.sources = frozenset(sources)
        self.pinned: dict[str, bytes] = {}
        self.refused: dict[str, int] = {}
        self.changed_hands = 0
        self.last_refused: str | None = None
        self._accepted: set[bytes] = set()

    @property
    def open(self) -> bool:
        """Taken from anyone (no sources given)."""
        return not self.sources

    def accepts(self, gid: bytes) -> bool:
        """The steady state: ``gid`` is pinned (or the topic is open)."""
        return not self.sources or gid in self._accepted

    def judge(self, gid: bytes, name: str | None, listed: Callable[[], Collection[bytes]]) -> Verdict:
        """The verdict on a message of the publisher ``gid`` that the graph names ``name``
        (None: not yet); ``listed()`` gives the GIDs the graph lists on the topic now (asked
        only when a source's name comes with a new GID). A refusal is counted."""
        if self.accepts(gid):
            return Verdict.ACCEPT
        if name is None:
            return Verdict.UNNAMED
        if name not in self.sources:
            self.count_refused(name)
            return Verdict.REFUSE
        old = self.pinned.get(name)
        if old is not None and old in listed():
            self.count_refused(f"a second publisher named {name} (GID {gid.hex()})")
            return Verdict.REFUSE
        if old is not None:
            self._accepted.discard(old)
            self.changed_hands += 1
        self.pinned[name] = gid
        self._accepted.add(gid)
        return Verdict.PINNED

    def count_refused(self, who: str) -> bool:
        """Count one refused message of ``who``; True for its first."""
        self.last_refused = who
        self.refused[who] = self.refused.get(who, 0) + 1
        return self.refused[who] == 1

    def name_of(self, gid: bytes) -> str | None:
        """The source name ``gid`` is pinned for, if any."""
        for name, pinned in self.pinned.items():
            if pinned == gid:
                return name
        return None
