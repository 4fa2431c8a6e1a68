"""Kinematics of a planar n-link flexible arm (seed §5.2.4.1, Eqs. 5.29–5.46).

Generalised coordinates ``q = [θ_1 … θ_n, v_11 … v_1m, …, v_n1 … v_nm]`` (N entries).
Link i's frame has absolute angle

    α_i = θ_1 + … + θ_i + w'_1(L_1) + … + w'_{i-1}(L_{i-1}),

which is *linear* in q (``α = A q``), and origin ``r_i`` (``r_1 = 0``). A point at
abscissa x on link i is ``p = r_i + R(α_i) [x, w_i(x)]ᵀ`` with ``w_i(x) = φ_i(x)·v_i``
(5.3, 5.29–5.30), and ``r_{i+1}`` is the tip of link i (5.33–5.34).

Erratum / deliberate deviation: (5.32) writes the joint-to-joint rotation due to the
tip slope as ``E_i = [[1, -w'], [w', 1]]``, the first-order expansion of a rotation by
w'. That matrix is not orthogonal: it stretches the next link by ``sqrt(1 + w'²)``. We
use the exact rotation ``R(w'_ie)``; both agree to first order in w', so (5.43)–(5.46)
are recovered by linearising ours, and the distal links keep their length.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.model.checks import InvalidValueError
from flexlink_sim.model.modes import ModeShapes

__all__ = ["Evaluation", "Kinematics", "PointSet"]

FloatArray = NDArray[np.float64]

# per link: positions (P_i, 2), Jacobians (P_i, 2, N), velocity-product accelerations (P_i, 2)
Evaluation = tuple[list[FloatArray], list[FloatArray], list[FloatArray] | None]

_S = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class PointSet:
    """Material points of each link: local abscissae and mode-shape values there.

    Attributes:
        x: per link, abscissae, shape ``(P_i,)`` [m]; the last point of each link is its tip.
        phi: per link, φ_i(x), shape ``(P_i, m_i)``.
    """

    x: tuple[FloatArray, ...]
    phi: tuple[FloatArray, ...]


class Kinematics:
    """Positions, Jacobians and velocity-product accelerations of points on the arm.

    Args:
        lengths: link lengths [m], shape ``(n,)``.
        shapes: the mode shapes of each link.
    """

    def __init__(self, lengths: Sequence[float], shapes: Sequence[ModeShapes]):
        if len(lengths) != len(shapes):
            raise ValueError("one set of mode shapes per link is needed")
        self.lengths = tuple(float(L) for L in lengths)
        self.shapes = tuple(shapes)
        self.n_links = len(self.lengths)
        self.modes_per_link = tuple(s.n_modes for s in self.shapes)
        self.n_coordinates = self.n_links + sum(self.modes_per_link)
        starts = self.n_links + np.concatenate([[0], np.cumsum(self.modes_per_link)])
        self.v_slices = tuple(slice(int(a), int(b)) for a, b in itertools.pairwise(starts))
        self.tip_phi = tuple(s.at(L) for s, L in zip(self.shapes, self.lengths, strict=True))
        self.tip_slope = tuple(s.at(L, 1) for s, L in zip(self.shapes, self.lengths, strict=True))
        n, N = self.n_links, self.n_coordinates
        # Row i < n: α_i of link i's frame; row n: orientation of the last link's tip.
        A = np.zeros((n + 1, N))
        for i in range(n + 1):
            A[i, : min(i + 1, n)] = 1.0
            for j in range(min(i, n)):
                A[i, self.v_slices[j]] = self.tip_slope[j]
        A[n, self.v_slices[n - 1]] = self.tip_slope[n - 1]
        self.angle_map = A
        self.tips = self.point_set([np.empty(0) for _ in self.lengths])
        self._link_point_sets: dict[int, PointSet] = {}

    def point_set(self, x_per_link: Sequence[FloatArray]) -> PointSet:
        """A :class:`PointSet` with the given abscissae plus each link's tip appended."""
        xs, phis = [], []
        for i, x in enumerate(x_per_link):
            xi = np.concatenate([np.asarray(x, dtype=float).ravel(), [self.lengths[i]]])
            if np.any(xi < 0.0) or np.any(xi > self.lengths[i] * (1 + 1e-12)):
                raise ValueError(f"abscissae of link {i + 1} must lie in [0, {self.lengths[i]}]")
            xs.append(xi)
            phis.append(self.shapes[i].evaluate(xi))
        return PointSet(tuple(xs), tuple(phis))

    def angles(self, q: FloatArray) -> FloatArray:
        """α_i of every link frame and the tip orientation, shape ``(n + 1,)`` [rad]."""
        return self.angle_map @ q

    def evaluate(self, points: PointSet, q: FloatArray, qd: FloatArray | None = None) -> Evaluation:
        """Positions, Jacobians and (if ``qd`` is given) velocity-product accelerations.

        For every point: ``p`` (P_i, 2) [m], ``J = ∂p/∂q`` (P_i, 2, N), and
        ``a0 = J̇ q̇`` (P_i, 2) [m/s²], the acceleration of the point when q̈ = 0.

        With y the point's local vector, ``ṗ = ṙ + R(ω S y + ẏ)`` and, for q̈ = 0,
        ``p̈ = r̈₀ + R(−ω² y + 2 ω S ẏ)`` (α and y are linear in q, so their second
        derivatives vanish with q̈).
        """
        A = self.angle_map
        alpha = A @ q
        omega = A @ qd if qd is not None else None
        N = self.n_coordinates
        r = np.zeros(2)
        Jr = np.zeros((2, N))
        ar = np.zeros(2)
        positions: list[FloatArray] = []
        jacobians: list[FloatArray] = []
        accels: list[FloatArray] = []
        for i in range(self.n_links):
            c, s = np.cos(alpha[i]), np.sin(alpha[i])
            R = np.array([[c, -s], [s, c]])
            SR = np.array([[-s, -c], [c, -s]])
            vs = self.v_slices[i]
            x, phi = points.x[i], points.phi[i]
            y = np.stack([x, phi @ q[vs]], axis=1)
            p = r + y @ R.T
            J = np.broadcast_to(Jr, (x.shape[0], 2, N)).copy()
            J += (y @ SR.T)[:, :, None] * A[i][None, None, :]
            J[:, :, vs] += R[:, 1][None, :, None] * phi[:, None, :]
            positions.append(p)
            jacobians.append(J)
            if omega is not None and qd is not None:
                w = omega[i]
                yd1 = phi @ qd[vs]
                # −ω² y + 2ω S ẏ with ẏ = [0, yd1]:  S ẏ = [−yd1, 0]
                local = np.stack([-(w**2) * x - 2.0 * w * yd1, -(w**2) * y[:, 1]], axis=1)
                a0 = ar + local @ R.T
                accels.append(a0)
                ar = a0[-1]
            r, Jr = p[-1], J[-1]
        return positions, jacobians, (accels if qd is not None else None)

    def tip(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip position p = k(θ, v) [m] ``(2,)`` and J = ∂k/∂q ``(2, N)`` from one evaluation."""
        positions, jacobians, _ = self.evaluate(self.tips, q)
        return positions[-1][-1], jacobians[-1][-1]

    def tip_slopes(self, q: FloatArray) -> FloatArray:
        """Slope w′_i(L_i) at each link's tip [rad], shape ``(..., n)`` for q ``(..., N)``."""
        q = np.asarray(q, dtype=float)
        return np.stack(
            [q[..., vs] @ ts for vs, ts in zip(self.v_slices, self.tip_slope, strict=True)], axis=-1
        )

    def tip_position(self, q: FloatArray) -> FloatArray:
        """End-effector position p = k(θ, v) (5.37, 5.43) in the base frame, shape ``(2,)`` [m].

        ``Σ_i R(α_i) [L_i, w_i(L_i)]``, in scalar arithmetic: the simulator publishes it at
        every step, and this is ~10× cheaper than :meth:`evaluate` for the one point.
        """
        alpha = self.angle_map @ q
        x = y = 0.0
        for i, vs in enumerate(self.v_slices):
            c, s = math.cos(alpha[i]), math.sin(alpha[i])
            w = float(self.tip_phi[i] @ q[vs])
            x += c * self.lengths[i] - s * w
            y += s * self.lengths[i] + c * w
        return np.array([x, y])

    def tip_jacobian(self, q: FloatArray) -> FloatArray:
        """J = [J_θ  J_v] = ∂k/∂q (5.41, 5.45–5.46), shape ``(2, N)``."""
        return self.tip(q)[1]

    def tip_velocity(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """ṗ = J_θ θ̇ + J_v v̇ (5.41), shape ``(2,)`` [m/s]."""
        return self.tip_jacobian(q) @ qd

    def link_points(self, q: FloatArray, samples_per_link: int = 20) -> FloatArray:
        """Points along the deformed arm, base first, shape ``(1 + n·samples, 2)`` [m]."""
        if samples_per_link < 1:
            raise ValueError("samples_per_link must be >= 1")
        pts = self._link_point_sets.get(samples_per_link)
        if pts is None:  # the mode shapes at the samples, evaluated once per sample count
            pts = self.point_set([np.linspace(0.0, L, samples_per_link + 1)[1:-1] for L in self.lengths])
            self._link_point_sets[samples_per_link] = pts
        positions, _, _ = self.evaluate(pts, q)
        return np.vstack([np.zeros((1, 2)), *positions])

    def default_gauges(self) -> list[tuple[int, float]]:
        """One gauge at the base of each link, (i, 0.0): the strain the energy law (5.23) uses."""
        return [(i, 0.0) for i in range(self.n_links)]

    def strain_matrix(self, gauges: Sequence[tuple[int, float]] | None = None) -> FloatArray:
        """Linear map from q to the curvature w''_i(x) at each gauge, shape ``(G, N)`` [1/m per m].

        Args:
            gauges: (link index from 0, abscissa x [m]) for each gauge; default: each
                link's base (:meth:`default_gauges`).

        Curvature is ``C q`` and its rate ``C q̇`` (the energy law 5.23 uses w''_i(0)).
        """
        if gauges is None:
            gauges = self.default_gauges()
        C = np.zeros((len(gauges), self.n_coordinates))
        for g, (link, x) in enumerate(gauges):
            if not 0 <= link < self.n_links:
                raise InvalidValueError(f"gauge {g}: link index {link} out of range")
            if not 0.0 <= x <= self.lengths[link]:
                raise InvalidValueError(
                    f"gauge {g}: x = {x} outside link {link + 1} [0, {self.lengths[link]}]"
                )
            C[g, self.v_slices[link]] = self.shapes[link].at(x, 2)
        return C
