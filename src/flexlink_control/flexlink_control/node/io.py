"""A controller node's publishers and subscriptions (node glue).

Part of :mod:`flexlink_control.node.controller_node`, kept apart so the node file is the
lifecycle's wiring. What is created on configure follows
:func:`flexlink_control.node.spec.topology`: the law's inputs, the references and
the hand-over ledger; the command publisher is a lifecycle publisher, silent while the
controller is inactive.

The law's inputs are read from raw CDR and the commands written as bytes
(:mod:`flexlink_msgs_py.codec.cdr`, :mod:`flexlink_msgs_py.codec.command_topics`): ``joint_command`` stamped
with the state answered, or ``effort_controller/commands`` (``command_topic``). In
lockstep, an input repeating the stamp last answered (the simulator re-sent a step whose
answer it did not get) is answered again with the same bytes. In the real-time host
(:mod:`flexlink_msgs_py.runtime.hosting`) the inputs come from the host's loop by a call,
not over DDS, and the commands go to the simulator by a call before they are published.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexlink_control.laws.protocol import INPUTS, Reference, Sample
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.codec.command_topics import CommandWriter
from flexlink_msgs_py.codec.handoff_status import ControllerStatus
from flexlink_msgs_py.errors import FlexlinkError
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.lockstep_gate import MatchGate
from flexlink_msgs_py.runtime.overload import ComputeLoad
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_msgs_py.topology import Topology

__all__ = ["ControllerIO"]


class ControllerIO:
    """The entities of one controller node (an rclpy ``LifecycleNode``). Messages are read
    here: the node gets ``on_sample(kind, sample)``, ``on_peer(status)`` and its
    ``reference`` set, or ``reject(counter, reason)`` for a message that cannot be read."""

    def __init__(
        self, node: Any, lockstep: bool, steady: Any, hosting: Hosting | None, pinned: PinnedInputs
    ) -> None:
        self.node = node
        self.pinned = pinned  # the inputs' sources (input_sources), over DDS
        self.hosting = hosting  # a node of the real-time host: inputs and commands by a call
        self.emit = hosting.publisher(node.get_fully_qualified_name()) if hosting is not None else None
        self._unhost: list[Callable[[], None]] = []
        self.lockstep = lockstep
        self.steady = steady  # an rclpy steady Clock
        self._timer: Any = None
        self.diag_pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        self.command_pub: Any = None
        self.handoff_pub: Any = None
        self.gate: MatchGate | None = None
        self.command_subscribers = 0
        self.writer: CommandWriter | None = None
        self.last_command: tuple[int, bytes] | None = None  # (stamp answered, bytes sent)
        self.input_subs: list[Any] = []
        self._entities: list[Any] = []
        self.load = ComputeLoad()  # real time: each answer's computation against the period

    def configure(
        self,
        io: Topology,
        law_inputs: frozenset[str],
        gauges: list[str],
        values: Mapping[str, Any],
        handler: Any,
    ) -> list[str]:
        """Create what a configured controller holds; returns the input kinds subscribed
        (of :data:`~flexlink_control.laws.protocol.INPUTS`, in that order)."""
        node, lockstep = self.node, self.lockstep
        model = node.model
        coordinates = names.coordinate_names(model.params.modes_per_link)
        wanted = {
            "state": (topics.STATE_SOURCES[values["state_source"]], coordinates),
            "joints": (topics.JOINT_STATES, names.joint_names(model.n_links)),
            "strain": (topics.STRAIN, gauges),
        }
        inputs = [(kind, *wanted[kind]) for kind in INPUTS if kind in law_inputs]
        command_subscribers = self.command_subscribers = values["lockstep_command_subscribers"]
        command_qos = qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_WRITER_QOS
        command_topic = values["command_topic"]
        assert command_topic in io.publishes, command_topic
        self.writer = CommandWriter(model.n_links, command_topic)
        self.command_pub = node.create_lifecycle_publisher(
            topics.message_class(topics.TOPIC_TYPES[command_topic]), command_topic, command_qos
        )
        self.handoff_pub = node.create_publisher(DiagnosticStatus, topics.CONTROLLER_HANDOFF, qos.HANDOFF_QOS)
        self.gate = MatchGate(node, [(self.command_pub, command_subscribers if lockstep else 0)])
        for i, (kind, topic, names_wanted) in enumerate(inputs):
            assert topic in io.subscribes, topic
            sub = self._subscribe_input(kind, topic, names_wanted, handler, i == 0)
            if sub is not None:
                self.input_subs.append(sub)
        joint_names = wanted["joints"][1]

        def on_reference(msg: JointTrajectory) -> None:
            if handler.refuses_references(topics.JOINT_REFERENCE):
                return
            try:  # a header stamp of zero starts it at the newest input's time
                stamp_ns, times, positions, velocities, accelerations = convert.read_joint_trajectory(
                    msg, joint_names
                )
                start = stamp_ns * 1e-9 if stamp_ns else handler.reference_time
                handler.schedule.follow(start, times, positions, velocities, accelerations)
            except FlexlinkError as exc:  # refused whole: the current motion goes on
                handler.reject("rejected_references", f"rejected joint_reference: {exc}")
                return
            handler.accept_reference(start, times)

        def on_handoff(msg: DiagnosticStatus) -> None:
            try:
                status = convert.read_controller_status(msg)
            except convert.ConversionError as exc:
                handler.reject("rejected_inputs", f"rejected {exc}")
                return
            handler.on_peer(status)

        if self.hosting is not None:  # the hosted peers' statuses come by a call
            me, resolved = node.get_fully_qualified_name(), node.resolve_topic_name(topics.CONTROLLER_HANDOFF)
            self._unhost.append(self.hosting.subscribe(resolved, me, lambda msg, _sender: on_handoff(msg)))
        self._entities += [
            *self.input_subs,
            node.create_subscription(JointTrajectory, topics.JOINT_REFERENCE, on_reference, qos.COMMAND_QOS),
            node.create_subscription(
                DiagnosticStatus,
                topics.CONTROLLER_HANDOFF,
                self.pinned.callback(topics.CONTROLLER_HANDOFF, on_handoff),
                qos.HANDOFF_QOS,
            ),
            self.handoff_pub,
        ]
        return [kind for kind, _, _ in inputs]

    def add(self, entity: Any) -> None:
        """An extra subscription of a subclass, destroyed with the others."""
        self._entities.append(entity)

    def _subscribe_input(self, kind: str, topic: str, wanted: list[str], handler: Any, first: bool) -> Any:
        read = cdr.JointStateReader(wanted).read
        repeats = self.lockstep and first  # one input kind answers a re-sent step

        def on_message(data: bytes) -> None:
            try:
                sample = read(data)
            except convert.ConversionError as exc:
                handler.reject("rejected_inputs", f"rejected {kind} input: {exc}")
                return
            last = self.last_command
            if repeats and last is not None and sample.stamp_ns == last[0]:
                if handler.ledger.active:
                    self._send(last[1])  # a re-sent step: its answer again
                return
            handler.on_sample(kind, sample)

        if self.hosting is not None:  # the host's loop hands us the message by a call
            name = self.node.get_fully_qualified_name()
            resolved = self.node.resolve_topic_name(topic)
            self._unhost.append(
                self.hosting.subscribe(resolved, name, lambda data, _sender: on_message(data))
            )
            return None
        profile = qos.state_qos(self.lockstep)
        callback = self.pinned.callback(topic, on_message)
        return self.node.create_subscription(JointState, topic, callback, profile, raw=True)

    def teardown(self) -> None:
        for unhost in self._unhost:
            unhost()
        self._unhost = []
        for entity in self._entities:
            if hasattr(entity, "publish"):
                self.node.destroy_publisher(entity)
            else:
                self.node.destroy_subscription(entity)
        if self.command_pub is not None:
            self.node.destroy_lifecycle_publisher(self.command_pub)
            self.command_pub = None
        self._entities, self.input_subs = [], []
        self.writer, self.last_command = None, None

    def publish_command(self, stamp: int, tau: Any, reference: Reference) -> None:
        """τ answering the state of ``stamp`` [ns], and the reference it followed."""
        assert self.writer is not None
        data = self.writer.encode(stamp, tau, reference.theta, reference.theta_dot)
        self._send(data)
        self.last_command = (stamp, data)

    def _send(self, data: bytes) -> None:
        if self.emit is not None:  # the host hands it to the simulator, then publishes it
            self.emit(self.command_pub, data)
        else:
            self.command_pub.publish(data)

    def publish_status(self, status: ControllerStatus) -> None:
        msg = convert.controller_status(status)
        if self.emit is not None:
            self.emit(self.handoff_pub, msg)
        else:
            self.handoff_pub.publish(msg)

    def publish_diagnostics(self, level: bytes, message: str, values: Mapping[str, object]) -> None:
        status = convert.diagnostic_status(self.node.get_fully_qualified_name(), level, message, dict(values))
        msg = convert.diagnostic_array(self.node.get_clock().now().nanoseconds, [status])
        if self.emit is not None:  # through the host: a hosted recorder records it too
            self.emit(self.diag_pub, msg)
        else:
            self.diag_pub.publish(msg)

    def start_timer(self, timeout_s: float, callback: Callable[[], None]) -> None:
        """The hand-over timeout, on the steady clock (sim time may wait for our answer)."""
        self.stop_timer()
        self._timer = self.node.create_timer(timeout_s, callback, clock=self.steady)

    def stop_timer(self) -> None:
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None

    def drop_pending(self) -> None:
        """Forget an answer held for the command subscribers to match, the last one sent,
        and the input period learnt (time jumped, or the controller stopped answering)."""
        self.last_command = None
        self.load.forget()
        if self.gate is not None:
            self.gate.pending = None

    def status(self, text: str) -> tuple[bytes, str]:
        """The status level and text: in real time, WARN while the answers take longer than
        the period (:attr:`load`), logged when that starts."""
        if self.lockstep:
            return convert.OK, text
        warn, text, started = self.load.status(time.monotonic(), text)
        if started:
            self.node.get_logger().warning(text)
        return (convert.WARN if warn else convert.OK), text

    def status_text(
        self, configured: bool, active: bool, commands: int, latest: tuple[int, Sample] | None
    ) -> str:
        if not configured:
            return "unconfigured"
        if not active:
            return "inactive"
        return "running" if commands else f"waiting for state ({self.waiting_text(latest)})"

    def waiting_text(self, latest: tuple[int, Sample] | None) -> str:
        """What an active controller that has not answered yet has seen, for its status."""
        seen = ", ".join(f"{s.topic_name}: {s.get_publisher_count()} publishers" for s in self.input_subs)
        if self.hosting is not None:
            seen = "inputs from the host's loop"
        newest = "none" if latest is None else str(latest[0])
        held = self.gate is not None and self.gate.pending is not None
        pending = f"; answer held for {self.command_subscribers} command subscribers" if held else ""
        return f"{seen}; newest stamp {newest}{pending}"
