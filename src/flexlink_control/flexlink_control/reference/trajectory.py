"""Time-parameterised joint references: a trajectory of waypoints interpolated as
ros2_control's joint_trajectory_controller does (pure: no ROS).

A :class:`Trajectory` has waypoints at times ``t_k`` after its start (seconds, strictly
increasing) with positions, and optionally velocities, and accelerations with them. Between
two waypoints the reference is the polynomial that matches what the points give:

* positions only → linear (θ̇_d constant on the segment, θ̈_d = 0);
* positions and velocities → cubic Hermite;
* positions, velocities and accelerations → quintic Hermite.

Before the first waypoint the trajectory runs from the state it started from (the
reference the controller was following when it arrived) to that waypoint, with the same
rule; after the last one it holds the last position at rest. Times are float seconds on
the controller's clock (sim time in lockstep).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.protocol import Reference
from flexlink_control.reference.shaping import Shaper
from flexlink_msgs_py.errors import FlexlinkError

__all__ = ["ReferenceSchedule", "Trajectory", "TrajectoryError", "quintic_rest_to_rest"]

FloatArray = NDArray[np.float64]


class TrajectoryError(FlexlinkError):
    """A trajectory that cannot be followed (the message says why); it is never applied."""


@dataclass(frozen=True)
class Trajectory:
    """Waypoints after ``start`` [s]; see the module docstring.

    Attributes:
        start: the time the trajectory starts [s].
        times: waypoint times after the start, ``(K,)`` [s], strictly increasing, ≥ 0.
        positions: ``(K, n)`` [rad]; velocities ``(K, n)`` [rad/s] or None;
            accelerations ``(K, n)`` [rad/s²] or None (only with velocities).
        initial: the reference at ``start`` (θ, θ̇, θ̈), the first segment's start.
    """

    start: float
    times: FloatArray
    positions: FloatArray
    velocities: FloatArray | None
    accelerations: FloatArray | None
    initial: Reference
    #: per segment (from the initial reference to point 0, then between points): the
    #: polynomial's coefficients (n, 3, deg + 1), its start [s after the start], its length [s]
    _coefficients: list[tuple[FloatArray, float, float]] = field(
        default_factory=list, init=False, repr=False, compare=False
    )
    _final: Reference = field(init=False, repr=False, compare=False)

    @classmethod
    def build(
        cls,
        start: float,
        times: Sequence[float] | FloatArray,
        positions: Sequence[Sequence[float]] | FloatArray,
        velocities: Sequence[Sequence[float]] | FloatArray | None = None,
        accelerations: Sequence[Sequence[float]] | FloatArray | None = None,
        initial: Reference | None = None,
    ) -> Trajectory:
        """A validated trajectory. ``initial`` defaults to the first point at rest.

        Raises:
            TrajectoryError: no points, times not finite / negative / not strictly
                increasing, a row of the wrong length, a value not finite,
                accelerations without velocities, or a start time not finite.
        """
        t = np.asarray(times, dtype=float).ravel()
        if t.size == 0:
            raise TrajectoryError("a trajectory needs at least one point")
        if not np.isfinite(start):
            raise TrajectoryError(f"start time must be finite, got {start}")
        if not np.all(np.isfinite(t)) or t[0] < 0.0:
            raise TrajectoryError(f"times_from_start must be finite and >= 0, got {t.tolist()}")
        if np.any(np.diff(t) <= 0.0):
            raise TrajectoryError(f"times_from_start must increase strictly, got {t.tolist()}")
        p = _rows("positions", positions, t.size, None)
        n = p.shape[1]
        v = None if velocities is None else _rows("velocities", velocities, t.size, n)
        a = None if accelerations is None else _rows("accelerations", accelerations, t.size, n)
        if a is not None and v is None:
            raise TrajectoryError("accelerations need velocities too")
        if initial is None:
            initial = Reference.setpoint(p[0])
        if initial.theta.size != n:
            raise TrajectoryError(f"the current reference has {initial.theta.size} joints, the points {n}")
        return cls(float(start), t, p, v, a, initial)

    @property
    def n_joints(self) -> int:
        return int(self.positions.shape[1])

    @property
    def end(self) -> float:
        """The time of the last waypoint [s]."""
        return self.start + float(self.times[-1])

    @property
    def kind(self) -> str:
        """``linear``, ``cubic`` or ``quintic``."""
        if self.accelerations is not None:
            return "quintic"
        return "cubic" if self.velocities is not None else "linear"

    def sample(self, t: float) -> Reference:
        """θ_d, θ̇_d, θ̈_d at time ``t`` [s]: the initial reference before the start, the
        last point at rest after the end."""
        tau = t - self.start
        if tau < 0.0:
            return self.initial
        if tau >= self.times[-1]:
            return self._final
        k = int(np.searchsorted(self.times, tau, side="right")) - 1  # -1: before the first point
        coefficients, t0, h = self._coefficients[k + 1]
        s = (tau - t0) / h
        powers = np.array([s**j for j in range(coefficients.shape[2])])
        p, dp, ddp = (coefficients @ powers).T  # (n, 3, deg + 1) · (deg + 1,): θ, θ̇h, θ̈h² per joint
        return Reference.of_finite(p, dp / h, ddp / (h * h))

    def __post_init__(self) -> None:
        """The polynomial of every segment, once: rows θ, θ̇·h, θ̈·h² of Σ c_j s^j as
        coefficients of s^j, shape ``(n, 3, deg + 1)``."""
        segments = []
        for k in range(-1, self.times.size - 1):
            p0, v0, a0, t0 = self._point(k)
            p1, v1, a1, t1 = self._point(k + 1)
            h = t1 - t0
            kind = self.kind
            if kind == "linear":
                c = [p0, p1 - p0]
            elif kind == "cubic":
                c = _cubic(p0, v0 * h, p1, v1 * h)
            else:
                c = _quintic(p0, v0 * h, a0 * h * h, p1, v1 * h, a1 * h * h)
            C = np.array(c).T  # (n, deg + 1): value coefficients
            deg = C.shape[1]
            j = np.arange(deg)
            D1 = np.zeros_like(C)
            D1[:, : deg - 1] = C[:, 1:] * j[1:]
            D2 = np.zeros_like(C)
            if deg > 2:
                D2[:, : deg - 2] = C[:, 2:] * (j[2:] * (j[2:] - 1))
            segments.append((np.stack([C, D1, D2], axis=1), t0, h))  # (n, 3, deg)
        self._coefficients.extend(segments)
        object.__setattr__(self, "_final", Reference.setpoint(self.positions[-1]))

    def _point(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        if k < 0:
            ref = self.initial
            return ref.theta, ref.theta_dot, ref.theta_ddot, 0.0
        zero = np.zeros(self.n_joints)
        v = self.velocities[k] if self.velocities is not None else zero
        a = self.accelerations[k] if self.accelerations is not None else zero
        return self.positions[k], v, a, float(self.times[k])


def _rows(name: str, values: object, count: int, n: int | None) -> FloatArray:
    try:
        rows = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError(f"{name}: every point needs one number per joint") from None
    if (
        rows.ndim != 2
        or rows.shape[0] != count
        or (n is not None and rows.shape[1] != n)
        or rows.shape[1] == 0
    ):
        want = f"{count} × {n}" if n is not None else f"{count} × n"
        raise TrajectoryError(f"{name}: need {want} values, got shape {rows.shape}")
    if not np.all(np.isfinite(rows)):
        raise TrajectoryError(f"{name} must be finite")
    return rows


def _cubic(p0: FloatArray, d0: FloatArray, p1: FloatArray, d1: FloatArray) -> list[FloatArray]:
    """Coefficients c_j of Σ c_j s^j on s ∈ [0, 1] with the values and (scaled) slopes."""
    return [p0, d0, 3 * (p1 - p0) - 2 * d0 - d1, 2 * (p0 - p1) + d0 + d1]


def _quintic(
    p0: FloatArray, d0: FloatArray, e0: FloatArray, p1: FloatArray, d1: FloatArray, e1: FloatArray
) -> list[FloatArray]:
    """As :func:`_cubic` with the (scaled) second derivatives too."""
    c3 = 10 * (p1 - p0) - 6 * d0 - 4 * d1 - 1.5 * e0 + 0.5 * e1
    c4 = -15 * (p1 - p0) + 8 * d0 + 7 * d1 + 1.5 * e0 - e1
    c5 = 6 * (p1 - p0) - 3 * d0 - 3 * d1 - 0.5 * e0 + 0.5 * e1
    return [p0, d0, 0.5 * e0, c3, c4, c5]


def quintic_rest_to_rest(
    start: float, theta_from: FloatArray, theta_to: FloatArray, duration: float
) -> Trajectory:
    """The minimum-jerk (quintic) move between two poses at rest in ``duration`` [s]:
    θ(s) = θ₀ + (θ₁ − θ₀)(10s³ − 15s⁴ + 6s⁵), s = t/T."""
    if not (np.isfinite(duration) and duration > 0.0):
        raise TrajectoryError(f"a move needs a duration > 0, got {duration}")
    a = np.asarray(theta_from, dtype=float)
    b = np.asarray(theta_to, dtype=float)
    zero = np.zeros((1, a.size))
    return Trajectory.build(start, [duration], b[None, :], zero, zero, initial=Reference.setpoint(a))


class ReferenceSchedule:
    """The reference a controller follows over time: set-points and trajectories, each
    from its start time on, a newer one replacing what was scheduled from its start; with
    an optional input shaper (:class:`flexlink_control.reference.shaping.Shaper`) in front.

    With a shaper or a ``move_duration``, the first :meth:`sample` that gives the measured
    joint angles θ₀ (at t₀) makes the set-point a move that starts from the arm at
    ``max(t₀, move_start)``: a step (shaped), or the quintic rest-to-rest move from θ₀ to
    the set-point in ``move_duration`` seconds. Without either the set-point is
    followed as given from the start (what an unshaped step experiment always did).

    Args:
        setpoint: the reference before anything else is scheduled.
        shaper: shapes the whole reference: r_s(t) = Σ A_i r(t − t_i).
        move_duration: > 0: set-points are reached by rest-to-rest quintics this long [s].
        move_start: the earliest time the first move starts [s].
        waypoints: instead, a move through these waypoints (times after its start), from
            the measured angles, starting as a move does.
    """

    def __init__(
        self,
        setpoint: Reference,
        shaper: Shaper | None = None,
        move_duration: float = 0.0,
        move_start: float = 0.0,
        waypoints: Trajectory | None = None,
    ):
        self.shaper = shaper
        self.move_duration = float(move_duration)
        self.move_start = float(move_start)
        self.waypoints = waypoints
        self._sources: list[tuple[float, Reference | Trajectory]] = [(-math.inf, setpoint)]
        self._begun = shaper is None and self.move_duration <= 0.0 and waypoints is None

    @property
    def latest(self) -> Reference | Trajectory:
        """What was scheduled last (a trajectory, or a set-point)."""
        return self._sources[-1][1]

    def set_point(self, setpoint: Reference, at: float) -> None:
        """Hold ``setpoint`` from time ``at`` [s] on: a step (shaped if there is a shaper),
        or with ``move_duration`` the rest-to-rest quintic to it from the reference then."""
        if self.move_duration > 0.0:
            zero = np.zeros((1, setpoint.theta.size))
            self.follow(at, [self.move_duration], setpoint.theta[None, :], zero, zero)
        else:
            self._insert(at, setpoint)

    def follow(
        self,
        start: float,
        times: Sequence[float] | FloatArray,
        positions: Sequence[Sequence[float]] | FloatArray,
        velocities: Sequence[Sequence[float]] | FloatArray | None = None,
        accelerations: Sequence[Sequence[float]] | FloatArray | None = None,
    ) -> Trajectory:
        """Schedule a trajectory from ``start`` [s]; its first segment starts from the
        (unshaped) reference scheduled at that time. Returns it.

        Raises:
            TrajectoryError: it cannot be followed; nothing is scheduled.
        """
        trajectory = Trajectory.build(start, times, positions, velocities, accelerations, self._raw(start))
        self._insert(start, trajectory)
        return trajectory

    def sample(self, t: float, theta: FloatArray | None = None) -> Reference:
        """θ_d, θ̇_d, θ̈_d at ``t`` [s]; ``theta``: the measured joint angles (see the class
        docstring: the first one starts a shaped or moving schedule from the arm)."""
        if not self._begun and theta is not None:
            self._begin(t, np.asarray(theta, dtype=float))
        self._forget(t)
        if self.shaper is None:
            return self._raw(t)
        return self.shaper.shape(self._raw, t)

    def _begin(self, t: float, theta: FloatArray) -> None:
        self._begun = True
        if len(self._sources) > 1:  # a trajectory came first: it is what to follow
            return
        target = self._sources[0][1]
        assert isinstance(target, Reference)
        self._sources = [(-math.inf, Reference.setpoint(theta))]
        start = max(t, self.move_start)
        if self.waypoints is not None:
            w = self.waypoints
            self.follow(start, w.times, w.positions, w.velocities, w.accelerations)
        elif self.move_duration > 0.0:
            zero = np.zeros((1, theta.size))
            self.follow(start, [self.move_duration], target.theta[None, :], zero, zero)
        else:
            self._insert(start, target)

    def _insert(self, start: float, source: Reference | Trajectory) -> None:
        kept = [s for s in self._sources if s[0] < start]
        self._sources = [*kept, (start, source)]

    def _raw(self, t: float) -> Reference:
        source: Reference | Trajectory = self._sources[0][1]
        for start, s in self._sources:
            if start <= t:
                source = s
            else:
                break
        return source.sample(t) if isinstance(source, Trajectory) else source

    def _forget(self, t: float) -> None:
        """Drop sources no sample at or after ``t`` can reach (the shaper looks back)."""
        horizon = t - (self.shaper.duration if self.shaper is not None else 0.0)
        while len(self._sources) > 1 and self._sources[1][0] <= horizon:
            self._sources.pop(0)
