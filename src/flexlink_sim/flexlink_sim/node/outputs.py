"""The simulator node's outputs: one step's messages, built and sent (node glue).

Part of :mod:`flexlink_sim.node.simulator_node`, kept apart so the node file stays the
protocol's wiring. ``joint_states`` and ``strain`` (the sensors) always go out; the other
topics only while someone subscribes, since each message costs ~10–30 µs to build and
send of a 1 ms period. Every per-step topic but the decimated marker goes out as bytes
written by :mod:`flexlink_msgs_py.codec.cdr` (rclpy's message conversion is ~85 µs of a receive
and ~25 µs of a publish here). In lockstep the step's messages are kept for a
re-send.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.runtime import fastdds
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_sim.model.dynamics import ArmModel
from flexlink_sim.simulation.simulator import Simulator

__all__ = ["WANTED_REFRESH_S", "SimPublisher"]

#: how long a topic's "someone subscribes" is taken as known [s] (a new subscriber's
#: discovery takes longer than this anyway)
WANTED_REFRESH_S = 0.1


def _nobody(_topic: str) -> bool:
    return False


def _diagnostics(
    name: str, level: bytes, message: str, values: dict[str, Any], hardware: str, now: int
) -> Any:
    status = convert.diagnostic_status(name, level, message, values, hardware_id=hardware)
    return convert.diagnostic_array(now, [status])


_NS = 1_000_000_000


class SimPublisher:
    """The simulator's publishers (docs/interface.md) and the messages of one step.

    Args:
        node: the simulator node (an rclpy ``Node``).
        values: its validated parameters (``gauge_links``, ``frame_id``,
            ``marker_decimation``, ``rate_hz``).
        hosting: the real-time host's deliveries (:mod:`flexlink_msgs_py.runtime.hosting`),
            when the node is one of its nodes: the messages go through it, and a topic a
            hosted node takes is wanted as one with a DDS subscriber.
    """

    def __init__(
        self,
        node: Any,
        model: ArmModel,
        lockstep: bool,
        values: Mapping[str, Any],
        hosting: Hosting | None = None,
    ):
        state = qos.state_qos(lockstep)
        types = {
            topics.JOINT_STATES: JointState,
            topics.STRAIN: JointState,
            topics.TRUE_STATE: JointState,
            topics.END_EFFECTOR: PointStamped,
            topics.CONTACT_WRENCH: WrenchStamped,
        }
        self.pub = {topic: node.create_publisher(cls, topic, state) for topic, cls in types.items()}
        self.pub[topics.ARM_MARKER] = node.create_publisher(
            Marker, topics.ARM_MARKER, qos.marker_qos(lockstep)
        )
        self.pub[topics.CLOCK] = node.create_publisher(Clock, topics.CLOCK, qos.clock_qos(lockstep))
        self.pub[topics.DIAGNOSTICS] = node.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS
        )
        self.model = model
        self.lockstep = lockstep
        self.logger = node.get_logger()
        self.emit = hosting.publisher(node.get_fully_qualified_name()) if hosting is not None else None
        self.hosted = hosting.subscribed if hosting is not None else _nobody
        #: messages the middleware refused (a reliable writer whose history stayed full for
        #: its blocking time: a subscriber not keeping up), dropped rather than let the loop
        #: die; lockstep re-sends what went unanswered
        self.publish_failures = 0
        self.frame_id: str = values["frame_id"]
        # 0: about 30 Hz (a view needs no more, and each marker costs ~0.2 ms of the step)
        self.marker_decimation: int = values["marker_decimation"] or max(1, round(values["rate_hz"] / 30.0))
        self.joint_names = names.joint_names(model.n_links)
        self.coordinate_names = names.coordinate_names(model.params.modes_per_link)
        self.gauge_names = names.gauge_names(values["gauge_links"])
        carry = hosting is not None  # the host's nodes read the values, not the bytes
        self.encode_joints = cdr.JointStateEncoder(self.joint_names, (True, True, True), carry=carry).encode
        self.encode_strain = cdr.JointStateEncoder(
            self.gauge_names, frame_id=self.frame_id, carry=carry
        ).encode
        self.encode_true_state = cdr.JointStateEncoder(self.coordinate_names, carry=carry).encode
        self.encode_point = cdr.StampedVectorEncoder(self.frame_id, 3).encode
        self.encode_wrench = cdr.StampedVectorEncoder(self.frame_id, 6).encode
        self._last_step: list[tuple[str, object]] = []  # lockstep: what the step out sent
        self._wanted: dict[str, tuple[bool, float]] = {}  # topic → (wanted, when asked)

    def wanted(self, topic: str) -> bool:
        """Someone takes ``topic``: a DDS subscriber, or a node of the same host. Asked of
        the middleware at most every :data:`WANTED_REFRESH_S` (~3 µs a topic a step)."""
        now = time.monotonic()
        cached = self._wanted.get(topic)
        if cached is not None and now - cached[1] < WANTED_REFRESH_S:
            return cached[0]
        pub = self.pub[topic]
        wanted = pub.get_subscription_count() > 0 or self.hosted(pub.topic_name)
        self._wanted[topic] = (wanted, now)
        return wanted

    def subscribers_matched(self, required: Mapping[str, int]) -> bool:
        return all(self.pub[t].get_subscription_count() >= c for t, c in required.items())

    def publish(self, sim: Simulator, wall_stamp_ns: int | None) -> int:
        """Step k's topics; stamps are sim time in lockstep (``wall_stamp_ns`` None), the
        node's clock otherwise. In lockstep joint_states goes last: it is what a controller
        answers, and the step's other topics are out before the answer comes. In real time
        it goes first: the loop's latency is its round trip. Returns the stamp [ns]."""
        sim_ns = round(sim.time * _NS)
        stamp = sim_ns if wall_stamp_ns is None else wall_stamp_ns
        idx = self.model.index
        meas = sim.measure()
        q, qd = sim.x[idx.q], sim.x[idx.qd]
        sent: list[tuple[str, object]] = []

        def send(topic: str, msg: object) -> None:
            if self.lockstep:  # kept for a re-send, sent or not
                sent.append((topic, msg))
            self._put(topic, msg)

        joints = self.encode_joints(stamp, meas.position, meas.velocity, sim.applied_effort)
        if not self.lockstep:
            send(topics.JOINT_STATES, joints)
        wanted = self.wanted
        if self.lockstep or wanted(topics.CLOCK):
            send(topics.CLOCK, cdr.encode_clock(sim_ns))
        if wanted(topics.TRUE_STATE):
            send(topics.TRUE_STATE, self.encode_true_state(stamp, q, qd))
        send(topics.STRAIN, self.encode_strain(stamp, meas.strain, meas.strain_rate))
        tip_wanted = wanted(topics.END_EFFECTOR)
        force_wanted = wanted(topics.CONTACT_WRENCH)
        if tip_wanted or force_wanted:
            p, force = sim.tip()
            if tip_wanted:
                send(topics.END_EFFECTOR, self.encode_point(stamp, p[:2]))
            if force_wanted:
                send(topics.CONTACT_WRENCH, self.encode_wrench(stamp, force[:2]))
        if sim.step_index % self.marker_decimation == 0 and wanted(topics.ARM_MARKER):
            send(topics.ARM_MARKER, self._marker(stamp, q))
        if self.lockstep:
            send(topics.JOINT_STATES, joints)
            self._last_step = sent
        return stamp

    def _marker(self, stamp: int, q: Any) -> Any:
        return convert.arm_marker(stamp, self.frame_id, self.model.kinematics.link_points(q, 16))

    def resend(self) -> None:
        """Lockstep: the step out, again, the same messages (its subscribers take each
        stamp once: see docs/interface.md, Timing)."""
        for topic, msg in self._last_step:
            self._put(topic, msg)

    def _put(self, topic: str, msg: object) -> None:
        if self.emit is not None:  # the host publishes it after the tick's command
            self.emit(self.pub[topic], msg)
            return
        try:
            self.pub[topic].publish(msg)
        except _rclpy.RCLError as exc:  # seen at 20 kHz: /clock to an in-process recorder
            self.publish_failures += 1
            if self.publish_failures == 1:
                self.logger.warning(f"dropped a message on {topic}, the transport refused it: {exc}")

    def diagnostics(self, name: str, level: bytes, message: str, values: dict[str, Any], clock: Any) -> None:
        self._put(
            topics.DIAGNOSTICS,
            _diagnostics(name, level, message, values, self.model.params.name, clock.now().nanoseconds),
        )

    def flush(self, timeout_s: float) -> None:
        """Wait until reliable subscribers have acknowledged everything published, at most
        ``timeout_s`` in all (a reader gone without leaving the graph yet never does)."""
        fastdds.wait_for_acks(self.pub.values(), timeout_s)
