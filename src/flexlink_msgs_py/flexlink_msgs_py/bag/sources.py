"""Who sent the commands: each publisher's spans of activity on a topic (pure: no ROS import).

The recorder feeds every command it logs here with its publisher (the GID from rclpy's
message info, named by the ROS graph: :mod:`flexlink_msgs_py.runtime.publishers`). A publisher's
span runs from its first command to its last, and is cut where it fell silent for longer
than ``gap_ns``: a hand-over gives the old controller's span, then the new one's; a
second publisher commanding at the same time gives two overlapping spans. The spans go
into the bag's metadata (``custom_data[SOURCES_KEY]``, JSON), so the report names the
node that actually commanded each interval, not the experiment's controller.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass

from flexlink_msgs_py.errors import InputError

__all__ = [
    "HOSTED",
    "SOURCES_KEY",
    "CommandSources",
    "SourcesError",
    "Span",
    "changed_hands",
    "dump_spans",
    "load_spans",
]

#: the bag metadata key (``custom_data``) of the command spans
SOURCES_KEY = "flexlink/command_sources"
#: how a publisher key of a node of the same host begins (it has no GID: its name is known)
HOSTED = "hosted:"

#: a publisher silent this long [ns] (of the recorder's clock) starts a new span when it
#: commands again: 0.5 s is 500 periods at 1 kHz, and more than any switch takes
GAP_NS = 500_000_000


class SourcesError(InputError):
    """Spans in a bag's metadata are malformed."""


@dataclass
class Span:
    """Commands from one publisher on one topic, without a silence longer than the gap.

    ``first_ns`` and ``last_ns`` are log times of the bag (the recorder's clock);
    ``publisher`` is the node's fully qualified name, or ``gid:<hex>`` if the graph never
    named it; ``gid`` the publisher's GID in hex ('' for a node of the same host, which
    sends by a call, and in bags recorded before the GIDs were kept). Two GIDs under one
    name are two publishers: a restarted node, or another that took its name."""

    topic: str
    publisher: str
    first_ns: int
    last_ns: int
    count: int
    gid: str = ""


class CommandSources:
    """Every publisher's spans, in the order they started."""

    def __init__(self, gap_ns: int = GAP_NS) -> None:
        if gap_ns <= 0:
            raise ValueError(f"gap_ns must be positive, got {gap_ns}")
        self.gap_ns = gap_ns
        self.spans: list[Span] = []
        self._open: dict[tuple[str, str], Span] = {}  # (topic, key) → its newest span
        self._names: dict[str, str] = {}  # key → node name, once the graph gave it

    def observe(self, topic: str, key: str, t_ns: int) -> bool:
        """One command on ``topic`` from the publisher ``key`` (e.g. its GID in hex),
        logged at ``t_ns``. Returns True for a publisher not seen on that topic before."""
        span = self._open.get((topic, key))
        if span is not None and t_ns - span.last_ns <= self.gap_ns:
            span.last_ns = max(span.last_ns, t_ns)
            span.count += 1
            return False
        new = Span(topic, key, t_ns, t_ns, 1)
        self.spans.append(new)
        self._open[(topic, key)] = new
        return span is None

    def name(self, key: str, node: str) -> None:
        """The graph says publisher ``key`` is ``node``."""
        self._names[key] = node

    def named(self, key: str) -> bool:
        return key in self._names

    def resolved(self) -> list[Span]:
        """The spans with each publisher's node name (``gid:<key>`` if never named)."""
        out = []
        for s in self.spans:
            who = self._names.get(s.publisher, f"gid:{s.publisher}")
            gid = "" if s.publisher.startswith(HOSTED) else s.publisher
            out.append(Span(s.topic, who, s.first_ns, s.last_ns, s.count, gid))
        return out


def dump_spans(spans: Iterable[Span]) -> str:
    return json.dumps([asdict(s) for s in spans], separators=(",", ":"))


def load_spans(text: str) -> list[Span]:
    """Spans from :func:`dump_spans`.

    Raises:
        SourcesError: the text is not such a list (the message says what is wrong)."""
    try:
        rows = json.loads(text)
        if not isinstance(rows, list):
            raise TypeError(f"a list, got {type(rows).__name__}")
        spans = []
        for row in rows:
            times = int(row["first_ns"]), int(row["last_ns"])
            gid = str(row.get("gid", ""))  # absent in bags recorded before the GIDs were kept
            span = Span(str(row["topic"]), str(row["publisher"]), *times, int(row["count"]), gid)
            if span.last_ns < span.first_ns or span.count < 1:
                raise ValueError(f"span {row} ends before it starts or has no command")
            spans.append(span)
        return spans
    except (ValueError, TypeError, KeyError) as exc:
        raise SourcesError(f"{SOURCES_KEY}: {exc}") from exc


def changed_hands(pairs: Iterable[tuple[str, str]]) -> dict[str, list[str]]:
    """The names that more than one publisher had: name → its GIDs in the order met, from
    ``(name, gid)`` pairs (a '' GID, a hosted node's, is left out). A restarted node has a
    new GID under its old name; so has a process that took the name of one that left."""
    gids: dict[str, list[str]] = {}
    for name, gid in pairs:
        if gid and gid not in gids.setdefault(name, []):
            gids[name].append(gid)
    return {name: g for name, g in gids.items() if len(g) > 1}
