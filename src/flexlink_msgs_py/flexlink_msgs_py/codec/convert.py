"""numpy ⇄ message conversion for every topic of docs/interface.md.

Builders take numpy arrays and a stamp in integer nanoseconds and return messages.
Readers validate what they read (lengths, finiteness, names; by name when the order
differs) and raise :class:`ConversionError`, which nodes turn into a diagnostic and a
rejected input, never into an applied one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped, WrenchStamped
from numpy.typing import NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker

from flexlink_msgs_py.codec.cdr import JointSample
from flexlink_msgs_py.codec.handoff_status import ControllerStatus
from flexlink_msgs_py.errors import ConversionError

__all__ = [
    "ERROR",
    "OK",
    "STALE",
    "WARN",
    "ControllerStatus",
    "ConversionError",
    "JointSample",
    "arm_marker",
    "clock",
    "controller_status",
    "covariance_array",
    "covariance_dims",
    "diagnostic_array",
    "diagnostic_status",
    "effort_command",
    "joint_state",
    "joint_trajectory",
    "ns_to_time",
    "point_stamped",
    "read_controller_status",
    "read_covariance",
    "read_effort_command",
    "read_force_reference",
    "read_joint_reference",
    "read_joint_state",
    "read_joint_trajectory",
    "read_point",
    "read_wrench_force",
    "time_to_ns",
    "wrench_stamped",
]

FloatArray = NDArray[np.float64]

_NS = 1_000_000_000
#: diagnostic levels
OK, WARN, ERROR, STALE = (
    DiagnosticStatus.OK,
    DiagnosticStatus.WARN,
    DiagnosticStatus.ERROR,
    DiagnosticStatus.STALE,
)


def ns_to_time(ns: int) -> Time:
    """Integer nanoseconds → builtin_interfaces/Time."""
    if ns < 0:
        raise ConversionError(f"negative time {ns} ns")
    return Time(sec=ns // _NS, nanosec=ns % _NS)


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _finite(name: str, values: FloatArray) -> FloatArray:
    if not np.all(np.isfinite(values)):
        raise ConversionError(f"{name} contains non-finite values")
    return values


# -- sensor_msgs/JointState: joint_states, strain, sim/true_state, vibration_modes, state_estimate


def joint_state(
    stamp_ns: int,
    names: Sequence[str],
    position: FloatArray,
    velocity: FloatArray,
    effort: FloatArray | None = None,
    frame_id: str = "",
) -> JointState:
    """A JointState with one entry per name (effort optional)."""
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = np.asarray(position, dtype=float).tolist()
    msg.velocity = np.asarray(velocity, dtype=float).tolist()
    if effort is not None:
        msg.effort = np.asarray(effort, dtype=float).tolist()
    if len(msg.position) != len(msg.name) or len(msg.velocity) != len(msg.name):
        raise ConversionError("position and velocity need one entry per name")
    return msg


def _order(got: Sequence[str], expected: Sequence[str]) -> list[int] | None:
    """Indices into ``got`` that give ``expected``; None when already in order."""
    got = list(got)
    if got == list(expected):
        return None
    if len(set(got)) != len(got):
        raise ConversionError(f"duplicate names in {got}")
    missing = [n for n in expected if n not in got]
    if missing:
        raise ConversionError(f"missing names {missing} (got {got})")
    index = {n: i for i, n in enumerate(got)}
    return [index[n] for n in expected]


def read_joint_state(msg: JointState, names: Sequence[str], require_effort: bool = False) -> JointSample:
    """Read position/velocity(/effort) of ``names`` from a JointState, by name."""
    n = len(msg.name)
    pos = np.asarray(msg.position, dtype=float)
    vel = np.asarray(msg.velocity, dtype=float)
    eff = np.asarray(msg.effort, dtype=float)
    if pos.shape != (n,) or vel.shape != (n,):
        raise ConversionError(f"{n} names but {pos.size} positions and {vel.size} velocities")
    if eff.size not in (0, n):
        raise ConversionError(f"{n} names but {eff.size} efforts")
    if require_effort and eff.size == 0:
        raise ConversionError("effort is required")
    order = _order(msg.name, names)
    if order is not None:
        pos, vel = pos[order], vel[order]
        eff = eff[order] if eff.size else eff
    return JointSample(
        stamp_ns=time_to_ns(msg.header.stamp),
        position=_finite("position", pos),
        velocity=_finite("velocity", vel),
        effort=_finite("effort", eff) if eff.size else None,
    )


# -- std_msgs/Float64MultiArray: effort_controller/commands, state_covariance


def effort_command(tau: FloatArray) -> Float64MultiArray:
    """Joint torques [T1..Tn] in the ros2_control JointGroupEffortController layout."""
    msg = Float64MultiArray()
    msg.data = np.asarray(tau, dtype=float).tolist()
    return msg


def read_effort_command(msg: Float64MultiArray, n_joints: int) -> FloatArray:
    """Torques of a command; exactly ``n_joints`` finite values."""
    tau = np.asarray(msg.data, dtype=float)
    if tau.shape != (n_joints,):
        raise ConversionError(f"expected {n_joints} efforts, got {tau.size}")
    return _finite("effort command", tau)


def covariance_dims(labels: Sequence[str]) -> list[tuple[str, int, int]]:
    """The layout of a square covariance over ``labels`` (label, size, stride): row-major,
    ``dim[0].label`` = ``state:`` + the labels."""
    n = len(labels)
    return [("state:" + ",".join(labels), n, n * n), ("state", n, n)]


def covariance_array(P: FloatArray, labels: Sequence[str]) -> Float64MultiArray:
    """A square covariance as a message (:func:`covariance_dims`)."""
    P = np.asarray(P, dtype=float)
    n = len(labels)
    if P.shape != (n, n):
        raise ConversionError(f"covariance of shape {P.shape} for {n} labels")
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=label, size=size, stride=stride)
        for label, size, stride in covariance_dims(labels)
    ]
    msg.data = P.ravel().tolist()
    return msg


def read_covariance(msg: Float64MultiArray) -> tuple[FloatArray, list[str]]:
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].size != dims[1].size or not dims[0].label.startswith("state:"):
        raise ConversionError("not a flexlink covariance layout")
    n = int(dims[0].size)
    data = np.asarray(msg.data, dtype=float)
    if data.size != n * n:
        raise ConversionError(f"{data.size} values for a {n}×{n} covariance")
    labels = dims[0].label[len("state:") :].split(",")
    if len(labels) != n:
        raise ConversionError(f"{len(labels)} labels for a {n}×{n} covariance")
    return _finite("covariance", data.reshape(n, n)), labels


# -- geometry: end_effector, contact_wrench, force_reference


def point_stamped(stamp_ns: int, frame_id: str, p: FloatArray) -> PointStamped:
    """A planar point [x, y] (z = 0) [m]."""
    msg = PointStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.point.x, msg.point.y = (float(v) for v in p[:2])
    return msg


def read_point(msg: PointStamped) -> FloatArray:
    return _finite("point", np.array([msg.point.x, msg.point.y]))


def wrench_stamped(stamp_ns: int, frame_id: str, force: FloatArray) -> WrenchStamped:
    """A planar force [Fx, Fy] (no torque) [N]."""
    msg = WrenchStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y = (float(v) for v in force[:2])
    return msg


def read_wrench_force(msg: WrenchStamped) -> FloatArray:
    return _finite("force", np.array([msg.wrench.force.x, msg.wrench.force.y]))


def read_force_reference(msg: WrenchStamped) -> FloatArray:
    """The desired contact force F_d [N] in the base frame (planar; z must be 0)."""
    if msg.wrench.force.z != 0.0:
        raise ConversionError("the arm is planar: force_reference must have force.z = 0")
    return read_wrench_force(msg)


# -- visualization_msgs/Marker: arm_marker


def arm_marker(stamp_ns: int, frame_id: str, points: FloatArray, width: float = 0.01) -> Marker:
    """LINE_STRIP through the points of the deformed arm, shape ``(P, 2)`` [m]."""
    msg = Marker()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.ns = "flexlink_arm"
    msg.id = 0
    msg.type = Marker.LINE_STRIP
    msg.action = Marker.ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = float(width)
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = 0.1, 0.45, 0.85, 1.0
    msg.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(points)[:, :2]]
    return msg


# -- rosgraph_msgs/Clock


def clock(stamp_ns: int) -> Clock:
    return Clock(clock=ns_to_time(stamp_ns))


# -- trajectory_msgs/JointTrajectory: joint_reference


def read_joint_reference(
    msg: JointTrajectory, names: Sequence[str]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """θ_d, θ̇_d, θ̈_d of the first point; missing rates default to zero."""
    if not msg.points:
        raise ConversionError("joint_reference has no points")
    point = msg.points[0]
    n = len(msg.joint_names)
    pos = np.asarray(point.positions, dtype=float)
    if pos.shape != (n,):
        raise ConversionError(f"{n} joint names but {pos.size} positions")
    vel = np.asarray(point.velocities, dtype=float) if len(point.velocities) else np.zeros(n)
    acc = np.asarray(point.accelerations, dtype=float) if len(point.accelerations) else np.zeros(n)
    if vel.shape != (n,) or acc.shape != (n,):
        raise ConversionError(f"{n} joint names but {vel.size} velocities and {acc.size} accelerations")
    order = _order(msg.joint_names, names)
    if order is not None:
        pos, vel, acc = pos[order], vel[order], acc[order]
    return _finite("positions", pos), _finite("velocities", vel), _finite("accelerations", acc)


def joint_trajectory(
    names: Sequence[str],
    stamp_ns: int,
    times: Sequence[float],
    positions: Sequence[Sequence[float]],
    velocities: Sequence[Sequence[float]] | None = None,
    accelerations: Sequence[Sequence[float]] | None = None,
) -> JointTrajectory:
    """A joint_reference message: header stamp ``stamp_ns`` (0: start on receipt) and one
    point per time [s after the start] with its positions (and rates)."""
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp = ns_to_time(stamp_ns)
    for k, t in enumerate(times):
        if not (np.isfinite(t) and t >= 0.0):
            raise ConversionError(f"time_from_start must be finite and >= 0, got {t}")
        ns = round(float(t) * _NS)
        point = JointTrajectoryPoint(positions=[float(x) for x in positions[k]])
        point.time_from_start = Duration(sec=ns // _NS, nanosec=ns % _NS)
        if velocities is not None:
            point.velocities = [float(x) for x in velocities[k]]
        if accelerations is not None:
            point.accelerations = [float(x) for x in accelerations[k]]
        msg.points.append(point)
    return msg


def read_joint_trajectory(
    msg: JointTrajectory, names: Sequence[str]
) -> tuple[int, FloatArray, FloatArray, FloatArray | None, FloatArray | None]:
    """A whole trajectory in ``names``' order: the header stamp [ns] (0: start now), each
    point's ``time_from_start`` [s] ``(K,)``, positions ``(K, n)``, and velocities and
    accelerations ``(K, n)`` if every point has them (None if none has). The times' order
    and the values' finiteness are the trajectory's to check
    (:class:`flexlink_control.reference.trajectory.Trajectory`)."""
    if not msg.points:
        raise ConversionError("joint_reference has no points")
    n = len(msg.joint_names)
    order = _order(msg.joint_names, names)

    def field(name: str) -> FloatArray | None:
        rows = [list(getattr(p, name)) for p in msg.points]
        sizes = {len(r) for r in rows}
        if sizes == {0} and name != "positions":
            return None
        if sizes != {n}:
            counts = ", ".join(str(len(r)) for r in rows)
            raise ConversionError(f"{n} joint names, but points have {counts} {name}")
        values = np.asarray(rows, dtype=float)
        return values if order is None else values[:, order]

    positions = field("positions")
    assert positions is not None
    times = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points])
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return stamp, times, positions, field("velocities"), field("accelerations")


# -- diagnostic_msgs: /diagnostics


def diagnostic_status(
    name: str, level: bytes, message: str, values: dict[str, object] | None = None, hardware_id: str = ""
) -> DiagnosticStatus:
    """One status; ``level`` is one of OK, WARN, ERROR, STALE of this module."""
    msg = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    msg.values = [KeyValue(key=k, value=str(v)) for k, v in (values or {}).items()]
    return msg


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.status = list(statuses)
    return msg


# -- diagnostic_msgs/DiagnosticStatus: controller_handoff


def controller_status(status: ControllerStatus) -> DiagnosticStatus:
    msg = DiagnosticStatus(level=OK, name=status.name, message="active" if status.active else "inactive")
    msg.values = [KeyValue(key="last_answered_ns", value=str(status.last_answered_ns))]
    if status.controller:
        msg.values.append(KeyValue(key="controller", value=status.controller))
    return msg


def read_controller_status(msg: DiagnosticStatus) -> ControllerStatus:
    if not msg.name or msg.message not in ("active", "inactive"):
        raise ConversionError(
            f"controller_handoff: need a name and 'active' or 'inactive', got {msg.message!r}"
        )
    values = {kv.key: kv.value for kv in msg.values}
    try:
        last = int(values["last_answered_ns"])
    except (KeyError, ValueError):
        raise ConversionError("controller_handoff: 'last_answered_ns' must be an integer") from None
    if last < -1:
        raise ConversionError(f"controller_handoff: last_answered_ns {last} < -1")
    return ControllerStatus(msg.name, msg.message == "active", last, values.get("controller", ""))
