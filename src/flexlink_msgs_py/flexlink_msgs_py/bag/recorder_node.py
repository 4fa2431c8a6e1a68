"""Recorder node: every flexlink topic (docs/interface.md) into a rosbag2, written with rosbags.

Subscriptions are raw (serialized CDR bytes), written as received, with the node's
clock as the log time (sim time when ``use_sim_time`` is set). A topic enters the bag
when its first message arrives, so the bag holds the topics that exist. MCAP storage by
default, sqlite3 on request. The ``experiment`` parameter (YAML text, set by
``scripts/launch.py``) goes into the bag's metadata, so a report needs only the bag, and
so do the spans of every command publisher (:mod:`flexlink_msgs_py.bag.sources`: which node
commanded when, from each command's publisher GID).
SIGINT and SIGTERM close the bag cleanly (see ``runner``); after a SIGKILL the messages
of an MCAP bag up to the kill remain readable with the ``mcap`` package (see README).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.bag import recorder_spec
from flexlink_msgs_py.bag.reader import EXPERIMENT_KEY
from flexlink_msgs_py.bag.sources import HOSTED, SOURCES_KEY, CommandSources, dump_spans
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.parameters.on_node import declare_table, undeclared_overrides
from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.publishers import PublisherDirectory, gid_key, with_message_info
from flexlink_msgs_py.runtime.runner import run_node

__all__ = ["RecorderNode", "main"]

_STATE_TOPICS = {
    topics.JOINT_STATES,
    topics.STRAIN,
    topics.TRUE_STATE,
    topics.END_EFFECTOR,
    topics.CONTACT_WRENCH,
    topics.VIBRATION_MODES,
    topics.STATE_ESTIMATE,
    topics.STATE_COVARIANCE,
}


#: what the simulator and the estimator send again, the same bytes, when a lockstep step
#: goes unanswered (the simulator's ``lockstep_resend_s``), and the controller's answer
#: to that repeated stamp: in lockstep the recorder keeps one copy
_RESENT_TOPICS = _STATE_TOPICS | {topics.CLOCK, topics.ARM_MARKER, topics.JOINT_COMMAND}

#: lockstep: topics whose stamp (header-first messages, and /clock) is the sim time of
#: their step, logged at it rather than when they arrive. A sample repaired late by the
#: reliable protocol arrived after later ones: a CI run's bag had inverse dynamics' last
#: 131 answers logged after sliding mode's first, 131 steps out of place in log order.
#: topics whose publishers are told apart (:mod:`flexlink_msgs_py.bag.sources`)
_COMMAND_TOPICS = (topics.JOINT_COMMAND, topics.EFFORT_COMMANDS)

#: how often a recorder still waiting for publishers says which [s]
_REPORT_WAIT_S = 5.0

_LOGGED_AT_STAMP = (_STATE_TOPICS - {topics.STATE_COVARIANCE}) | {  # a Float64MultiArray: no stamp
    topics.CLOCK,
    topics.ARM_MARKER,
    topics.JOINT_COMMAND,
}


class RecorderNode(Node):
    """Records the topics of its ``topics`` parameter into the bag ``bag``.

    ``hosting``: a node of the real-time host (:mod:`flexlink_control.suite.host`, in
    lockstep) is also handed what the other hosted nodes publish, by a call
    (:class:`~flexlink_msgs_py.runtime.hosting.Hosting`), the bytes their publishers
    send; its DDS subscriptions record the nodes outside the host (an intruder, an outside
    controller), as a recorder of its own process would."""

    def __init__(self, name: str = "recorder", hosting: Hosting | None = None, **kwargs: Any):
        super().__init__(name, **kwargs)
        values = declare_table(self, recorder_spec.PARAMETERS, {})
        for warning in undeclared_overrides(self):
            self.get_logger().warning(warning)
        if not values["bag"]:
            raise ParameterError("parameter 'bag' is required")
        bag, storage, mode, experiment = (
            values["bag"],
            values["storage"],
            values["mode"],
            values["experiment"],
        )
        wanted = recorder_spec.topology(values, self.get_parameter("use_sim_time").value).subscribes
        self.ready_publishers = recorder_spec.ready_requirements(values)
        self.path = Path(bag)
        if self.path.exists():
            raise ParameterError(f"parameter 'bag': {self.path} exists already")
        self.typestore = get_typestore(Stores.ROS2_KILTED)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(self.path, version=9, storage_plugin=plugin)
        self.writer.open()
        if experiment:
            self.writer.set_custom_data(EXPERIMENT_KEY, experiment)
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        lockstep = self.lockstep = mode == "lockstep"
        self._last: dict[str, bytes] = {}  # lockstep: the last message of each re-sent topic
        self._dedupe = _RESENT_TOPICS if lockstep else set()
        self.repeats_dropped = 0
        self.sources = CommandSources()
        # a command publisher is named by the graph as soon as it lists the node, asked at
        # most every 50 ms: a 0.3 s lockstep run was over before a 0.5 s retry asked again,
        # and at the end the controllers had left the graph (its bag said "gid:…")
        self.directory = PublisherDirectory(self, retry_s=0.05)
        self.readers: dict[str, Subscription[Any]] = {}
        for topic in wanted:
            profile = qos.STATUS_QOS
            if topic in _STATE_TOPICS:
                profile = qos.LOCKSTEP_QOS if lockstep else qos.RECORD_SENSOR_QOS
            elif topic in (
                topics.JOINT_COMMAND,
                topics.EFFORT_COMMANDS,
                topics.JOINT_REFERENCE,
                topics.FORCE_REFERENCE,
            ):
                profile = qos.LOCKSTEP_QOS if lockstep else qos.RECORD_COMMAND_QOS
            elif topic == topics.ARM_MARKER:
                profile = qos.marker_qos(lockstep)
            elif topic == topics.CLOCK:
                profile = qos.LOCKSTEP_QOS
            elif topic == topics.CONTROLLER_HANDOFF:
                profile = qos.HANDOFF_QOS
            msg_type = topics.message_class(topics.TOPIC_TYPES[topic])
            log = self._make_callback(topic)
            callback = self._with_source(topic, log) if topic in _COMMAND_TOPICS else log
            self.readers[topic] = self.create_subscription(
                msg_type,
                topic,
                callback,  # type: ignore[arg-type]
                profile,
                raw=True,
            )
            if hosting is not None:
                own = self.get_fully_qualified_name()
                hosting.subscribe(self.resolve_topic_name(topic), own, self._hosted(topic, log))
        self.closed = False
        self.status_pub = self.create_publisher(DiagnosticStatus, topics.RECORDER_STATUS, qos.HANDOFF_QOS)
        self.ready = False
        self._waiting_since = time.monotonic()
        # on the steady clock: on sim time it would wait for the /clock that waits for it
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ready_timer = self.create_timer(0.02, self.on_ready_timer, clock=steady)
        self._naming_timer = self.create_timer(0.05, self.on_naming_timer, clock=steady)

    def unmatched(self) -> dict[str, tuple[int, int]]:
        """Topics of ``ready_publishers`` whose reader has not matched its count yet:
        (matched, wanted) each."""
        out = {}
        for topic, wanted in self.ready_publishers.items():
            matched = self.readers[topic].get_publisher_count()
            if matched < wanted:
                out[topic] = (matched, wanted)
        return out

    def on_ready_timer(self) -> None:
        """Say 'ready' (latched) once every reader has matched its publishers; until then,
        every 5 s, which ones it still waits for."""
        missing = self.unmatched()
        now = time.monotonic()
        if missing:
            if now - self._waiting_since >= _REPORT_WAIT_S:
                self._waiting_since = now
                waits = ", ".join(f"{t} {m}/{w}" for t, m, w in ((t, *c) for t, c in missing.items()))
                self.get_logger().info(f"waiting for publishers (matched/wanted): {waits}")
            return
        self._ready_timer.cancel()
        self.ready = True
        counts: dict[str, object] = {t: self.readers[t].get_publisher_count() for t in self.ready_publishers}
        name = self.get_fully_qualified_name()
        self.status_pub.publish(convert.diagnostic_status(name, convert.OK, recorder_spec.READY, counts))
        if self.ready_publishers:
            self.get_logger().info("every reader matched its publishers: ready")

    def _hosted(self, topic: str, log: Callable[[bytes], int | None]) -> Callable[[Any, str], None]:
        """The handler of ``topic``'s hosted messages: bytes from the raw publishers, a
        message (statuses, diagnostics) serialized as its publisher would."""
        sources = self.sources if topic in _COMMAND_TOPICS else None
        type_name, store = topics.TOPIC_TYPES[topic], self.typestore

        def canonical(msg: Any) -> bytes:
            # rclpy's serialize_message leaves the CDR alignment padding uninitialised (the
            # same Marker serialized twice differed in it, measured), and Fast DDS pads the
            # payload to 4 bytes: rosbags writes the padding as zeros, which is what the
            # recorder of its own process receives for a marker or a hand-over status
            data = bytes(
                store.serialize_cdr(store.deserialize_cdr(serialize_message(msg), type_name), type_name)
            )
            return data + bytes(-len(data) % 4)

        def on_hosted(msg: Any, sender: str) -> None:
            log_ns = log(msg if isinstance(msg, bytes) else canonical(msg))
            if sources is not None and log_ns is not None:
                key = HOSTED + sender  # no GID between hosted nodes: the name is known
                if sources.observe(topic, key, log_ns):
                    sources.name(key, sender)

        return on_hosted

    def _with_source(self, topic: str, log: Callable[[bytes], int | None]) -> Callable[..., None]:
        sources, directory = self.sources, self.directory

        def on_command(data: bytes, info: dict[str, Any]) -> None:
            log_ns = log(data)
            if log_ns is None:  # closed, or a re-sent repeat
                return
            key = gid_key(info)
            sources.observe(topic, key, log_ns)
            if not sources.named(key):
                node = directory.lookup(topic, key)
                if node is not None:
                    sources.name(key, node)
                    self.get_logger().info(f"{topic}: commands from {node}")

        return with_message_info(on_command)

    def on_naming_timer(self) -> None:
        """Name the publishers the graph did not list yet while they are still in it: one
        that stopped commanding (a short run, an intruder's burst) is asked again too."""
        self._name_the_unnamed(force=False)

    def _name_the_unnamed(self, force: bool = True) -> None:
        """Ask the graph for publishers it did not name yet (``force``: even if it was asked
        less than the directory's retry interval ago, as at close: one that commanded for
        less than that interval, before discovery had its node name, was asked only while
        it was unknown: a CI run's intruder, 0.4 s of commands)."""
        if not self.context.ok():  # a ROS shutdown: no graph to ask
            return
        for span in self.sources.spans:
            if span.publisher and not self.sources.named(span.publisher):
                node = self.directory.lookup(span.topic, span.publisher, force=force)
                if node is not None:
                    self.sources.name(span.publisher, node)
                    self.get_logger().info(f"{span.topic}: commands from {node}")

    def _make_callback(self, topic: str) -> Callable[[bytes], int | None]:
        resolved = self.resolve_topic_name(topic)
        type_name = topics.TOPIC_TYPES[topic]

        dedupe = topic in self._dedupe
        at_stamp = self.lockstep and topic in _LOGGED_AT_STAMP

        def on_message(data: bytes) -> int | None:
            """Log ``data``; its log time [ns], or None if it was not logged."""
            if self.closed:
                return None
            if dedupe:
                if self._last.get(topic) == data:
                    self.repeats_dropped += 1
                    return None
                self._last[topic] = data
            conn = self.connections.get(topic)
            if conn is None:
                conn = self.writer.add_connection(resolved, type_name, typestore=self.typestore)
                self.connections[topic] = conn
                self.counts[topic] = 0
                self.get_logger().info(f"recording {resolved} ({type_name})")
            log_ns = cdr.leading_stamp_ns(data) if at_stamp else self.get_clock().now().nanoseconds
            self.writer.write(conn, log_ns, data)  # type: ignore[arg-type]
            self.counts[topic] += 1
            return log_ns

        return on_message

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._name_the_unnamed()
            if self.sources.spans:
                self.writer.set_custom_data(SOURCES_KEY, dump_spans(self.sources.resolved()))
            self.writer.close()
            total = sum(self.counts.values())
            repeats = f" ({self.repeats_dropped} re-sent repeats left out)" if self.repeats_dropped else ""
            self.get_logger().info(
                f"closed {self.path}: {total} messages on {len(self.counts)} topics{repeats}"
            )


def main(args: list[str] | None = None) -> int:
    return run_node(
        RecorderNode, "recorder", args=args, before_destroy=RecorderNode.close, table=recorder_spec.PARAMETERS
    )


if __name__ == "__main__":
    raise SystemExit(main())
