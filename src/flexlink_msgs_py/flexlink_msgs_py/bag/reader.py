"""Read a flexlink rosbag2 (written by the recorder) into numpy arrays, without a ROS graph.

Uses ``rosbags`` only: no rclpy, no running nodes. Times are seconds of simulated time,
the run's own: a bag whose recorder missed the first steps starts where it started
(:attr:`RunData.recorded_from_s` > 0), it is never shifted to 0. Only a real-time bag
without ``/clock`` (wall stamps, nothing to map them) counts from its first
``sim/true_state``. Stamped messages use their header stamp; commands
(``Float64MultiArray``, no header) use the recorder's log time, which in lockstep is the
sim clock of the step they answer. In real time, stamps and log times are wall time,
and the recorded ``/clock`` maps them to sim time (see ``_Clock``).

The recorder stores the experiment that produced the bag in the bag's metadata
(``custom_data[EXPERIMENT_KEY]``, YAML), so a report needs nothing but the bag, and the
spans of each command publisher (``custom_data[SOURCES_KEY]``): :meth:`RunData.commanders`
says which node, and which controller plugin (from its hand-over status), commanded when.
The suite's controllers put the reference they followed into each ``joint_command``
(position θ_d, velocity θ̇_d): :attr:`RunData.followed` is what was tracked, step by step.

A bag with junk is still a bag: the recorder keeps whatever it received (a foreign node
in the run's domain, a corrupt sample), and the reader leaves out, and counts per topic
(:attr:`RunData.skipped`), each message it cannot decode and each one whose layout is not
its topic's (a JointState with other joint names or array sizes than the topic's most
common, a command of another width). On the command topics the recorder's spans say
which publishers were sending then. A topic left with no message is read as absent.
"""

from __future__ import annotations

import hashlib
import struct
from collections import Counter
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py import topics
from flexlink_msgs_py.bag.recorder_spec import EXPERIMENT_KEY
from flexlink_msgs_py.bag.sources import SOURCES_KEY, SourcesError, Span, load_spans
from flexlink_msgs_py.codec import cdr
from flexlink_msgs_py.errors import ConversionError, InputError
from flexlink_msgs_py.yaml_files import YamlFileError, parse_yaml, read_yaml

__all__ = [
    "EXPERIMENT_KEY",
    "REQUIRED_TOPICS",
    "BagError",
    "Commander",
    "Diagnostic",
    "MissingTopicsError",
    "RunData",
    "Signal",
    "Skipped",
    "bag_metadata",
    "header_stamps",
    "read_run",
    "storage_errors",
    "topic_digests",
]

FloatArray = NDArray[np.float64]

#: key of the recorder's experiment description in the bag's ``custom_data``
#: topics without which there is no run to report (and one of the command topics:
#: ``joint_command``, else ``effort_controller/commands``)
REQUIRED_TOPICS = (topics.TRUE_STATE,)
_NS = 1e-9
_JOINT_STATE = "sensor_msgs/msg/JointState"  # decoded with the numpy codec, a topic at once


class BagError(InputError):
    """The bag cannot be read: missing, empty, corrupt, or not a flexlink run."""


class MissingTopicsError(BagError):
    """The bag lacks topics a report needs; ``missing`` names them."""

    def __init__(self, path: Path, missing: list[str], present: list[str]):
        self.missing = missing
        super().__init__(
            f"{path}: missing topic(s) {', '.join(missing)} "
            f"(present: {', '.join(present) if present else 'none'})"
        )


@dataclass(frozen=True)
class Signal:
    """Named samples: times ``t`` [s] ``(k,)``, ``position``/``velocity`` ``(k, m)``,
    optional ``effort`` ``(k, m)``, column ``names`` ``(m,)``."""

    t: FloatArray
    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray | None = None

    def column(self, name: str) -> int:
        return self.names.index(name)


@dataclass(frozen=True)
class Diagnostic:
    """One ``DiagnosticStatus`` of ``/diagnostics``: when it was recorded [s] (the
    recorder's clock, which is sim time in lockstep), node name, level (0 OK, 1 WARN,
    2 ERROR, 3 STALE), message and key/values."""

    t: float
    name: str
    level: int
    message: str
    values: Mapping[str, str]


@dataclass(frozen=True)
class Commander:
    """A node that commanded the arm from ``t_from`` to ``t_to`` [s] (its first and last
    command, without a silence over the recorder's gap): its fully qualified name, the
    controller plugin it hosts ('' for a node that does not say, e.g. an outside
    controller), how many commands it sent in that span, and its publisher's GID (hex; ''
    for a node of the same host, and in older bags)."""

    t_from: float
    t_to: float
    node: str
    controller: str
    commands: int
    gid: str = ""

    @property
    def label(self) -> str:
        """The plugin's name, else the node's."""
        return self.controller or self.node


@dataclass(frozen=True)
class Skipped:
    """Messages of one topic the reader left out: ``count`` of the topic's ``of``, and why
    (``reason``: 'undecodable', or what is foreign about their layout); ``publishers``:
    on a command topic, the nodes the recorder saw sending on it while they were logged
    (its spans), else empty (the bag does not say)."""

    topic: str
    reason: str
    count: int
    of: int
    publishers: tuple[str, ...] = ()

    @property
    def whole_topic(self) -> bool:
        """Nothing of the topic could be read: it is reported as absent."""
        return self.count >= self.of

    def text(self) -> str:
        """One line for a report, e.g. ``joint_command: 3 of 2001 messages undecodable
        (sent while /intruder, /energy_controller commanded), skipped``."""
        what = f"all {self.count} messages" if self.whole_topic else f"{self.count} of {self.of} messages"
        who = f" (sent while {', '.join(self.publishers)} commanded)" if self.publishers else ""
        end = ": the topic is read as absent" if self.whole_topic else ", skipped"
        return f"{self.topic}: {what} {self.reason}{who}{end}"


class _Skips:
    """What :func:`read_run` leaves out, by topic and reason: the log times [ns]."""

    def __init__(self) -> None:
        self.times: dict[tuple[str, str], list[int]] = {}

    def add(self, topic: str, reason: str, log_ns: int) -> None:
        self.times.setdefault((topic, reason), []).append(log_ns)

    def resolve(self, counts: Mapping[str, int], spans: list[Span]) -> list[Skipped]:
        out = []
        for (topic, reason), times in self.times.items():
            lo, hi = min(times), max(times)
            senders = sorted(
                {
                    s.publisher
                    for s in spans
                    if _relative(s.topic) == topic and s.first_ns <= hi and s.last_ns >= lo
                }
            )
            out.append(
                Skipped(topic, reason, len(times), max(counts.get(topic, 0), len(times)), tuple(senders))
            )
        return sorted(out, key=lambda k: (k.topic, k.reason))


@dataclass
class RunData:
    """One recorded run. Arrays ``(k, ·)`` per topic; ``None`` for a topic not recorded."""

    path: Path
    topics: dict[str, int]  # topic → message count
    experiment: dict[str, Any]  # the launcher's description; {} if the bag has none
    t0_ns: int  # the stamp [ns] of t = 0: sim time 0, or a bag without /clock's first true state
    sim_time_from_clock: bool  # real time: times mapped to sim time through /clock
    true_state: Signal
    command_t: FloatArray  # (k,) [s]
    command: FloatArray  # (k, n) [N·m]
    joint_states: Signal | None = None  # the measurements, when read with ``measurements``
    state_estimate: Signal | None = None
    end_effector_t: FloatArray | None = None
    end_effector: FloatArray | None = None  # (k, 2) [m]
    contact_t: FloatArray | None = None
    contact_force: FloatArray | None = None  # (k, 2) [N], the force of the tip on the surface
    force_reference_t: FloatArray | None = None
    force_reference: FloatArray | None = None  # (k, 2) [N], force_reference messages (F_d)
    reference_t: FloatArray | None = None
    reference: FloatArray | None = None  # (k, n) θ_d of joint_reference's first point [rad]
    #: the reference the controllers followed, from the ``joint_command`` messages that
    #: carry it (position, velocity): the time of the state each answered [s] ``(k,)``,
    #: θ_d [rad] and θ̇_d [rad/s] ``(k, n)``; ``None`` when no command carried one
    followed_t: FloatArray | None = None
    followed: FloatArray | None = None
    followed_rate: FloatArray | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    #: ``controller_handoff`` statuses: (t [s], node name, active) in recorded order
    handoffs: list[tuple[float, str, bool]] = field(default_factory=list)
    #: node name → the controller plugin it hosts, from its hand-over statuses
    handoff_controllers: dict[str, str] = field(default_factory=dict)
    #: who sent the commands read into ``command``, in the order they started; empty for
    #: a bag recorded before the recorder kept them
    command_sources: list[Commander] = field(default_factory=list)
    #: messages left out (junk, foreign layouts), by topic and reason
    skipped: list[Skipped] = field(default_factory=list)

    def commanders(self) -> list[Commander]:
        """:attr:`command_sources`, each named by the plugin its node announced."""
        named = self.handoff_controllers
        return [
            Commander(c.t_from, c.t_to, c.node, c.controller or named.get(c.node, ""), c.commands, c.gid)
            for c in self.command_sources
        ]

    def switches(self) -> list[tuple[float, str]]:
        """Live controller switches: (t [s], the node that took over), for every
        activation after the first (the first is the controller active at start)."""
        out: list[tuple[float, str]] = []
        current = None
        for t, name, on in self.handoffs:
            if on and name != current:
                if current is not None:
                    out.append((t, name))
                current = name
        return out

    @property
    def n_joints(self) -> int:
        return int(self.command.shape[1])

    @property
    def recorded_from_s(self) -> float:
        """The time [s] of the first recorded true state: 0 when the bag holds the run
        from its first step."""
        return float(self.true_state.t[0])

    @property
    def starts_late(self) -> bool:
        """The recorder missed the run's first steps (more than one period)."""
        t = self.true_state.t
        period = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        return t.size > 1 and self.recorded_from_s > 1.5 * period


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class _Clock:
    """Recorded nanoseconds → seconds of simulated time (``sim_stamps``: the stamps are
    sim time already; else, without a ``/clock`` to map them, since the first true state).

    In lockstep every stamp and log time is sim time already. In real time they are wall
    time, and a simulator that misses periods simulates less than the wall clock shows.
    The recorded ``/clock`` (reliable, one message per step, in order) gives each step's
    sim time. The simulator stamps a step's state, then publishes its ``/clock``, so the
    step's ``/clock`` is logged after the state's stamp (one host clock). A true state is
    the first ``/clock`` logged at or after its stamp, and later than the previous true
    state's. Log times alone do not do: a recorder that stalls and then takes what queued
    in per-topic batches logs a stall's true states before their clocks, which put them
    all on one old step (flat runs, then a jump: the steps seen in θ(t) of a real-time
    run on a loaded machine; tests/scripts/test_report.py reproduces them). This is
    exact unless true states were lost while the recorder stalled (then the survivors
    sit up to that many steps early, until the next step logged on time). A message
    stamped like a true state (the measurements, the estimate of that measurement, the
    tip) is that step; commands, references and diagnostics are the step of the last
    ``/clock`` logged before them (a command is applied when it arrives)."""

    def __init__(self, truth: _Series, clock: list[tuple[int, Any]], sim_stamps: bool = False):
        first = 0 if sim_stamps else int(truth.data.stamp_ns[0])
        self.mapped = len(clock) >= 2
        self.stamp_sim: dict[int, int] = {}
        if self.mapped:
            self.clock_log = np.array([log for log, _ in clock], dtype=np.int64)
            self.clock_sim = np.array([_clock_ns(m) for _, m in clock], dtype=np.int64)
            sims = self._match_stamps(truth.data.stamp_ns)
            self.stamp_sim = dict(zip(truth.data.stamp_ns.tolist(), sims.tolist(), strict=True))
            first = 0  # the recorded /clock is the run's sim time
        self.origin = first

    def _match_stamps(self, stamps: NDArray[np.int64]) -> NDArray[np.int64]:
        """Sim time [ns] of each true state (wall ``stamps``, increasing): step k_j =
        max(k_{j-1} + 1, first clock logged at or after s_j); past the last clock, on
        at the clocks' median step."""
        first = np.searchsorted(self.clock_log, stamps, side="left")
        j = np.arange(len(stamps))
        k = j + np.maximum.accumulate(first - j)
        last = len(self.clock_sim) - 1
        step = int(np.median(np.diff(self.clock_sim)))
        return np.asarray(self.clock_sim[np.minimum(k, last)] + np.maximum(k - last, 0) * step)

    def _logs_to_sim(self, logs: NDArray[np.int64]) -> NDArray[np.int64]:
        idx = np.clip(np.searchsorted(self.clock_log, logs, side="right") - 1, 0, None)
        return np.asarray(self.clock_sim[idx])

    def logs(self, ns: list[int] | NDArray[np.int64]) -> FloatArray:
        """Seconds for recorder log times."""
        raw = np.asarray(ns, dtype=np.int64)
        sim = self._logs_to_sim(raw) if self.mapped else raw
        return np.asarray((sim - self.origin) * _NS)

    def stamps(self, ns: list[int] | NDArray[np.int64], logs: list[int] | NDArray[np.int64]) -> FloatArray:
        """Seconds for header stamps (``logs``: their log times, for a stamp no true
        state carries)."""
        if not self.mapped:
            return np.asarray((np.asarray(ns, dtype=np.int64) - self.origin) * _NS)
        by_log = self.logs(logs)
        return np.array(
            [
                (self.stamp_sim[s] - self.origin) * _NS if s in self.stamp_sim else fallback
                for s, fallback in zip(np.asarray(ns).tolist(), by_log, strict=True)
            ]
        )


@dataclass(frozen=True)
class _Series:
    """A recorded JointState topic: log times ``(k,)`` and the decoded messages."""

    logs: NDArray[np.int64]
    data: cdr.JointStateSeries


def _series(
    logged: list[tuple[int, bytes]],
    topic: str,
    skips: _Skips,
    optional: tuple[bool, bool, bool] = (False, False, False),
) -> _Series | None:
    """The JointStates of ``topic`` decoded; those that are junk or of a foreign layout
    left out into ``skips``; None if none is left."""
    if not logged:
        return None
    try:
        data = cdr.decode_joint_states([raw for _, raw in logged], optional)
        return _Series(np.array([log for log, _ in logged], dtype=np.int64), data)
    except ConversionError:
        pass  # one message at a time, below: the fast path stays the one for clean bags
    decoded: list[tuple[int, bytes, cdr.JointStateData]] = []
    for log_ns, raw in logged:
        try:
            decoded.append((log_ns, raw, cdr.decode_joint_state(raw)))
        except ConversionError:
            skips.add(topic, "undecodable", log_ns)
    groups: dict[tuple[Any, ...], list[tuple[int, bytes]]] = {}
    for log_ns, raw, msg in decoded:
        m = len(msg.names)
        sizes = (msg.position.size, msg.velocity.size, msg.effort.size)
        layout = tuple(size if not opt else size in (0, m) for size, opt in zip(sizes, optional, strict=True))
        consistent = all(size in (0, m) for size in sizes)
        groups.setdefault((msg.names, layout, consistent), []).append((log_ns, raw))
    good = [key for key in groups if key[2]]
    if not good:
        for (_names, _layout, _ok), items in groups.items():
            for log_ns, _ in items:
                skips.add(topic, "malformed: arrays neither empty nor one value per name", log_ns)
        return None
    best = max(good, key=lambda key: len(groups[key]))  # the topic's layout: its most messages'
    for key, items in groups.items():
        if key != best:
            reason = _foreign(key, best)
            for log_ns, _ in items:
                skips.add(topic, reason, log_ns)
    kept = groups[best]  # in log order, as the bag has them
    data = cdr.decode_joint_states([raw for _, raw in kept], optional)
    return _Series(np.array([log for log, _ in kept], dtype=np.int64), data)


def _foreign(key: tuple[Any, ...], best: tuple[Any, ...]) -> str:
    """Why JointStates of the layout ``key`` are not the topic's (``best``)."""
    names, layout, consistent = key
    if not consistent:
        return "malformed: arrays neither empty nor one value per name"
    if names != best[0]:
        shown = ", ".join(names[:4]) + (", …" if len(names) > 4 else "")
        return f"of a foreign layout: names ({shown}), not the topic's ({len(best[0])} names)"
    return f"of a foreign layout: arrays of {layout} values, not the topic's {best[1]}"


def _joint_signal(series: _Series, clock: _Clock) -> Signal:
    d = series.data
    t = clock.stamps(d.stamp_ns, series.logs)
    m = len(d.names)
    if d.position.shape[1] != m or d.velocity.shape[1] != m:
        raise BagError(f"{m} names but {d.position.shape[1]} positions, {d.velocity.shape[1]} velocities")
    effort = d.effort if d.effort.shape[1] == m else None
    return Signal(t, d.names, d.position, d.velocity, effort)


def read_run(
    path: Path | str, require: Iterable[str] = REQUIRED_TOPICS, measurements: bool = False
) -> RunData:
    """Read the run recorded in the rosbag2 directory ``path``.

    Deserialising is what costs (~40 µs a message with rosbags), so only what a report
    uses is read, and the JointState topics (nearly every message) are decoded all at once
    by :func:`flexlink_msgs_py.codec.cdr.decode_joint_states`:
    the measured ``joint_states`` with ``measurements``, the tip and contact topics only
    when the experiment has a contact surface (or the bag does not say).

    Raises:
        BagError: no such bag, no ``metadata.yaml``, unreadable storage, or no messages.
        MissingTopicsError: a topic of ``require`` is absent (or has no messages).
    """
    path = Path(path)
    custom, experiment = bag_metadata(path)
    typestore = get_typestore(Stores.ROS2_KILTED)
    wanted = {
        topics.TRUE_STATE,
        topics.JOINT_COMMAND,
        topics.EFFORT_COMMANDS,
        topics.STATE_ESTIMATE,
        topics.JOINT_REFERENCE,
        topics.DIAGNOSTICS,
        topics.CONTROLLER_HANDOFF,
        *require,
    }
    if measurements:
        wanted.add(topics.JOINT_STATES)
    if experiment.get("mode") != "lockstep":  # stamps are wall time: /clock maps them
        wanted.add(topics.CLOCK)
    if experiment.get("contact") or not experiment:
        wanted |= {topics.END_EFFECTOR, topics.CONTACT_WRENCH, topics.FORCE_REFERENCE}
    rows: dict[str, list[tuple[int, Any]]] = {t: [] for t in wanted}
    skips = _Skips()
    with storage_errors(path), Reader(path) as reader:
        counts: dict[str, int] = {}
        selected: dict[int, str] = {}
        for conn in reader.connections:
            rel = _relative(conn.topic)
            counts[rel] = counts.get(rel, 0) + conn.msgcount
            if rel in wanted:
                selected[conn.id] = rel
        present = sorted(t for t, c in counts.items() if c > 0)
        missing = [t for t in require if counts.get(t, 0) == 0]
        if not any(counts.get(t, 0) for t in (topics.JOINT_COMMAND, topics.EFFORT_COMMANDS)):
            missing.append(f"{topics.JOINT_COMMAND} (or {topics.EFFORT_COMMANDS})")
        if missing:
            raise MissingTopicsError(path, missing, present)
        chosen = [c for c in reader.connections if c.id in selected]
        for conn, log_ns, raw in reader.messages(connections=chosen):
            topic = selected[conn.id]
            if conn.msgtype == _JOINT_STATE:
                rows[topic].append((log_ns, raw))  # decoded below, all at once
                continue
            try:
                rows[topic].append((log_ns, typestore.deserialize_cdr(raw, conn.msgtype)))
            except SerdeError:
                skips.add(topic, "undecodable", log_ns)
    for topic in require:  # counted in the metadata but absent from the storage
        if not rows.get(topic):
            raise MissingTopicsError(path, [topic], present)

    try:
        spans = load_spans(custom[SOURCES_KEY]) if SOURCES_KEY in custom else []
        truth = _series(rows[topics.TRUE_STATE], topics.TRUE_STATE, skips)
        if truth is None:
            lost = "; ".join(k.text() for k in skips.resolve(counts, spans) if k.topic == topics.TRUE_STATE)
            raise BagError(f"{path}: no {topics.TRUE_STATE} message can be read: {lost}")
        clock = _Clock(truth, rows.get(topics.CLOCK, []), sim_stamps=experiment.get("mode") == "lockstep")
        t0 = clock.origin
        true_state = _joint_signal(truth, clock)
        sent = _series(rows[topics.JOINT_COMMAND], topics.JOINT_COMMAND, skips, optional=(True, True, False))
        stamped = sent is not None
        efforts = _widest_agreed(rows[topics.EFFORT_COMMANDS], skips) if not stamped else []
        if not stamped and not efforts:
            raise MissingTopicsError(path, [f"{topics.JOINT_COMMAND} (or {topics.EFFORT_COMMANDS})"], present)
        if sent is not None:  # position and velocity: the reference followed, from the suite's controllers
            command_t = clock.logs(sent.logs)
            command = sent.data.effort
        else:
            command_t = clock.logs([log for log, _ in efforts])
            command = np.array([v for _, v in efforts], dtype=float)
        run = RunData(
            path=path,
            topics=counts,
            experiment=experiment,
            t0_ns=t0,
            sim_time_from_clock=clock.mapped,
            true_state=true_state,
            command_t=command_t,
            command=command,
        )
        if sent is not None and sent.data.position.shape[1] == sent.data.velocity.shape[1] == run.n_joints:
            d = sent.data
            carried = np.isfinite(d.position).all(axis=1) & np.isfinite(d.velocity).all(axis=1)
            if carried.any():
                answered = clock.stamps(d.stamp_ns[carried], sent.logs[carried])
                order = np.argsort(answered, kind="stable")  # arrival order: by the state answered
                run.followed_t = answered[order]
                run.followed, run.followed_rate = d.position[carried][order], d.velocity[carried][order]
        measured = _series(rows.get(topics.JOINT_STATES, []), topics.JOINT_STATES, skips)
        if measured is not None:
            run.joint_states = _joint_signal(measured, clock)
        estimate = _series(rows[topics.STATE_ESTIMATE], topics.STATE_ESTIMATE, skips)
        if estimate is not None:
            run.state_estimate = _joint_signal(estimate, clock)
        if rows.get(topics.END_EFFECTOR):
            ee = [m for _, m in rows[topics.END_EFFECTOR]]
            run.end_effector_t = clock.stamps(
                [_stamp_ns(m) for m in ee], [g for g, _ in rows[topics.END_EFFECTOR]]
            )
            run.end_effector = np.array([[m.point.x, m.point.y] for m in ee])
        if rows.get(topics.CONTACT_WRENCH):
            cw = [m for _, m in rows[topics.CONTACT_WRENCH]]
            run.contact_t = clock.stamps(
                [_stamp_ns(m) for m in cw], [g for g, _ in rows[topics.CONTACT_WRENCH]]
            )
            run.contact_force = np.array([[m.wrench.force.x, m.wrench.force.y] for m in cw])
        if rows.get(topics.FORCE_REFERENCE):
            fr = rows[topics.FORCE_REFERENCE]
            run.force_reference_t = clock.logs([log for log, _ in fr])
            run.force_reference = np.array([[m.wrench.force.x, m.wrench.force.y] for _, m in fr])
        refs = [(log, m) for log, m in rows[topics.JOINT_REFERENCE] if len(m.points)]
        if refs:
            run.reference_t = clock.logs([log for log, _ in refs])
            run.reference = np.array([list(m.points[0].positions) for _, m in refs], dtype=float)
        for log_ns, arr in rows[topics.DIAGNOSTICS]:
            # the log time: a node's stamp may be wall time while the run is on sim time
            t = float(clock.logs([log_ns])[0])
            for st in arr.status:
                level = st.level if isinstance(st.level, int) else int.from_bytes(bytes(st.level), "little")
                values = {kv.key: kv.value for kv in st.values}
                run.diagnostics.append(Diagnostic(t, st.name, level, st.message, values))
        for log_ns, st in rows[topics.CONTROLLER_HANDOFF]:
            if st.message in ("active", "inactive"):
                run.handoffs.append((float(clock.logs([log_ns])[0]), str(st.name), st.message == "active"))
                plugin = next((kv.value for kv in st.values if kv.key == "controller"), "")
                if plugin:
                    run.handoff_controllers[str(st.name)] = str(plugin)
        used = topics.JOINT_COMMAND if stamped else topics.EFFORT_COMMANDS
        for span in spans:
            if _relative(span.topic) == used:
                t_from, t_to = clock.logs([span.first_ns, span.last_ns])
                run.command_sources.append(
                    Commander(float(t_from), float(t_to), span.publisher, "", span.count, span.gid)
                )
        run.skipped = skips.resolve(counts, spans)
    except SourcesError as exc:
        raise BagError(f"{path}: metadata {exc}") from exc
    except (AttributeError, TypeError, ValueError) as exc:
        if isinstance(exc, BagError):
            raise
        raise BagError(f"{path}: messages are not those of a flexlink run: {exc}") from exc
    return run


def bag_metadata(path: Path) -> tuple[dict[str, str], dict[str, Any]]:
    """The ``custom_data`` of the bag at ``path`` and the experiment the recorder stored in
    it ({} if none).

    Raises:
        BagError: not a bag directory, or its metadata cannot be read.
    """
    if not path.is_dir():
        raise BagError(f"{path}: not a rosbag2 directory")
    try:
        custom = _custom_data(path)
    except YamlFileError as exc:
        raise BagError(f"{path}: cannot read the bag: {exc.detail}{_recovery_hint(path)}") from None
    experiment: dict[str, Any] = {}
    if EXPERIMENT_KEY in custom:
        try:
            # written by PyYAML (the launcher's yaml.safe_dump), so read back by PyYAML's
            # rules: its null and its unquoted "y" or "1e5" mean what PyYAML meant by them
            loaded = parse_yaml(custom[EXPERIMENT_KEY], f"metadata {EXPERIMENT_KEY}", scalars="pyyaml")
        except YamlFileError as exc:
            raise BagError(f"{path}: {exc}") from None
        if isinstance(loaded, dict):
            experiment = loaded
    return custom, experiment


@contextmanager
def storage_errors(path: Path) -> Iterator[None]:
    """Turn what reading a bag's storage raises into a one-line :class:`BagError`: rosbags'
    own errors, and what its MCAP and metadata parsers let through (found by fuzzing:
    tests/flexlink_msgs_py/bag/test_fuzz_reader.py). A :class:`BagError` passes as it is."""
    try:
        yield
    except BagError:
        raise
    except (
        ReaderError,
        OSError,
        KeyError,
        ValueError,
        AssertionError,
        IndexError,
        EOFError,
        struct.error,
        TypeError,
    ) as exc:
        raise BagError(f"{path}: cannot read the bag: {_one_line(exc)}{_recovery_hint(path)}") from exc
    except (MemoryError, OverflowError) as exc:  # rosbags allocates what a record's size field says
        raise BagError(
            f"{path}: cannot read the bag: a record claims more bytes than can be read "
            f"({type(exc).__name__}): the storage is corrupt{_recovery_hint(path)}"
        ) from None


def _recovery_hint(path: Path) -> str:
    """What to try on an unreadable bag with an MCAP file: the recorder may have been
    killed before it wrote the file's end and ``metadata.yaml``."""
    if not any(path.glob("*.mcap")):
        return ""
    return (
        f" (if its recorder was killed, `scripts/recover_bag.py {path} NEW` rewrites what "
        "reached the disk into a new bag)"
    )


def _widest_agreed(logged: list[tuple[int, Any]], skips: _Skips) -> list[tuple[int, Any]]:
    """The Float64MultiArray commands of the width most of them have, as (log time,
    values); the others left out into ``skips``."""
    widths = Counter(len(msg.data) for _, msg in logged)
    if not widths:
        return []
    ((width, _),) = widths.most_common(1)
    kept = []
    for log_ns, msg in logged:
        if len(msg.data) == width:
            kept.append((log_ns, msg.data))
        else:
            skips.add(
                topics.EFFORT_COMMANDS, f"of a foreign layout: {len(msg.data)} values, not {width}", log_ns
            )
    return kept


def header_stamps(path: Path, topic: str) -> list[int]:
    """The header stamps [ns] of ``topic``'s messages (a relative name, e.g.
    ``sim/true_state``) in the bag at ``path``, in the order they were recorded, read from
    the raw CDR without decoding the rest.

    Raises:
        BagError: the bag cannot be read, or a message is too short for a stamp."""
    out: list[int] = []
    try:
        with Reader(Path(path)) as reader:
            connections = [c for c in reader.connections if _relative(c.topic) == topic]
            for _conn, _t, raw in reader.messages(connections=connections):
                out.append(cdr.leading_stamp_ns(raw))
    except (OSError, ReaderError, struct.error) as exc:
        raise BagError(f"{path}: {_one_line(exc)}") from None
    return out


def topic_digests(path: Path) -> dict[str, tuple[int, str]]:
    """Per topic of the bag at ``path``: the message count and the SHA-256 of its raw CDR
    messages in order (two bags with equal digests hold the same bytes)."""
    digests: dict[str, tuple[int, Any]] = {}
    with Reader(Path(path)) as reader:
        for conn, _t, raw in reader.messages():
            count, digest = digests.get(conn.topic, (0, hashlib.sha256()))
            digest.update(raw)
            digests[conn.topic] = (count + 1, digest)
    return {topic: (count, digest.hexdigest()) for topic, (count, digest) in digests.items()}


def _clock_ns(msg: Any) -> int:
    return int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)


def _custom_data(path: Path) -> dict[str, str]:
    """The ``custom_data`` of the bag's ``metadata.yaml`` (rosbag2 format version ≥ 6);
    entries that are not text are left out.

    Raises:
        YamlFileError: no such file, not a file, not text or not YAML (one line)."""
    doc = read_yaml(path / "metadata.yaml", scalars="yaml")  # rosbags writes plain YAML
    info = doc.get("rosbag2_bagfile_information", {}) if isinstance(doc, dict) else {}
    custom = info.get("custom_data") if isinstance(info, dict) else None
    if not isinstance(custom, dict):
        return {}
    return {str(k): v for k, v in custom.items() if isinstance(v, str)}


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (YAML's and rosbags' span several)."""
    return " ".join(str(exc).split())


def _relative(topic: str) -> str:
    """A recorded topic name as the interface names it, whatever the suite's namespace:
    ``/arm1/joint_states`` → ``joint_states``, and ``/arm1/clock`` → ``/clock`` (launch.py
    moves the absolute topics under a suite's namespace too)."""
    for name in topics.TOPIC_TYPES:
        tail = "/" + name.lstrip("/")
        if topic == tail or topic.endswith(tail):
            return name
    return topic
