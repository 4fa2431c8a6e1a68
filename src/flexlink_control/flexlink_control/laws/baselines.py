"""Two baseline laws practitioners compare against, written as controller plugins through
the public interface only (:mod:`flexlink_control.laws.plugins`, :mod:`flexlink_control.laws.protocol`,
the parameter table), as a user's law would be (pure: no ROS).

* ``joint_pd``: independent joint PD, the rigid-arm controller, with optional damping on
  each link's base strain rate:

      τ_i = K_p,i (θ_d,i − θ_i) + K_d,i (θ̇_d,i − θ̇_i) − K_s,i ẇ″_i

  (K_s = 0: the plain rigid-arm PD; the strain term adds the links' own damping, a
  collocated rate feedback like the energy law's K_i term).
* ``lqr``: linear-quadratic regulation of the whole state x = [q, q̇] about the set-point,
  designed on the model linearised there and discretised at the control rate (exact ZOH):
  P from the discrete Riccati equation AᵀPA − P − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q = 0
  (:func:`scipy.linalg.solve_discrete_are`), K = (R + BᵀPB)⁻¹ BᵀPA, and

      τ = u* − K (x − x*),

  x* = [θ_d, v*, θ̇_d, 0] with v* the link deflection that holds the arm still at θ_d and
  u* the torque that does (both zero without gravity). Meant for the Kalman estimate
  (``state_source: estimate``). The gain is designed at the ``setpoint`` parameter; a
  ``joint_reference`` moves x* but keeps that gain.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Bound, Param
from flexlink_sim.model.dynamics import ArmModel, dynamics

__all__ = ["JOINT_PD", "LQR", "JointPD", "JointPDGains", "LQRController", "LQRWeights", "lqr_design"]

FloatArray = NDArray[np.float64]


# -- joint PD ---------------------------------------------------------------------------
@dataclass(frozen=True)
class JointPDGains:
    """K_p [N·m/rad] > 0, K_d [N·m·s/rad] > 0, K_s [N·m·s·m] ≥ 0, each ``(n,)``."""

    kp: FloatArray = gain(1.0, "N m/rad", "K_p: proportional gain")
    kd: FloatArray = gain(0.5, "N m s/rad", "K_d: derivative gain")
    ks: FloatArray = gain(
        0.0, "N m s m", "K_s: damping on the link's base strain rate (0: none)", NONNEGATIVE
    )

    def __post_init__(self) -> None:
        if not (self.kp.shape == self.kd.shape == self.ks.shape and self.kp.ndim == 1):
            raise ValueError(
                f"kp, kd, ks must be (n,) alike, got {self.kp.shape}, {self.kd.shape}, {self.ks.shape}"
            )


class JointPD:
    """Independent joint PD with optional base-strain-rate damping (module docstring)."""

    inputs = frozenset({"joints", "strain"})

    def __init__(self, gains: JointPDGains):
        self.gains = gains

    def reset(self) -> None:
        """Nothing to reset: the law has no internal state."""

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        g = self.gains
        pd = g.kp * (reference.theta - sample.theta) + g.kd * (reference.theta_dot - sample.theta_dot)
        if not np.any(g.ks):
            return ControlOutput(pd)
        if sample.strain_rate is None:
            raise LawError("joint_pd with ks > 0 needs the strain rate")
        return ControlOutput(pd - g.ks * sample.strain_rate, {"strain_damping": -g.ks * sample.strain_rate})


JOINT_PD = ControllerPlugin(name="joint_pd", law=JointPD, gains_type=JointPDGains)


# -- LQR --------------------------------------------------------------------------------
def _weight(default: float, units: str, text: str, bound: Bound = NONNEGATIVE) -> Any:
    return gain(default, units, text, bound, per_joint=False)


@dataclass(frozen=True)
class LQRWeights:
    """Diagonal weights: Q on θ, v, θ̇, v̇ (each block the same), R on τ; Q ≥ 0, R > 0."""

    q_theta: float = _weight(100.0, "1/rad^2", "Q weight on each joint error θ − θ_d")
    q_modes: float = _weight(0.0, "1/m^2", "Q weight on each modal coordinate v − v*")
    q_theta_dot: float = _weight(1.0, "s^2/rad^2", "Q weight on each joint rate")
    q_modes_dot: float = _weight(1.0, "s^2/m^2", "Q weight on each modal rate")
    r: float = _weight(1.0, "1/(N m)^2", "R weight on each torque", POSITIVE)

    def __post_init__(self) -> None:
        q = (self.q_theta, self.q_modes, self.q_theta_dot, self.q_modes_dot)
        if not all(np.isfinite(x) and x >= 0 for x in q) or not (np.isfinite(self.r) and self.r > 0):
            raise ValueError(f"LQR weights need Q >= 0 and R > 0, got Q {q}, R {self.r}")

    def matrices(self, n: int, n_coordinates: int) -> tuple[FloatArray, FloatArray]:
        m = n_coordinates - n
        diag = [self.q_theta] * n + [self.q_modes] * m + [self.q_theta_dot] * n + [self.q_modes_dot] * m
        return np.diag(diag), self.r * np.eye(n)


def equilibrium(model: ArmModel, theta: FloatArray, iterations: int = 20) -> tuple[FloatArray, FloatArray]:
    """(q*, u*): the deflection v* that holds the arm still at joint angles ``theta`` and
    the torque u* that does, from q̈ = 0 at q̇ = 0 (Newton on the modal rows; without
    gravity v* = 0 and u* = 0)."""
    n, N = model.n_links, model.n_coordinates
    q = np.concatenate([theta, np.zeros(N - n)])

    def residual(q: FloatArray) -> FloatArray:  # the static generalized forces, G + K q
        return np.asarray(model.gravity(q) + model.stiffness @ q)

    for _ in range(iterations):
        r = residual(q)[n:]
        if np.max(np.abs(r), initial=0.0) < 1e-12:
            break
        J = np.column_stack(
            [(residual(q + e)[n:] - residual(q - e)[n:]) / 2e-7 for e in np.eye(N)[n:] * 1e-7]
        )
        q[n:] -= np.linalg.solve(J, r)
    return q, residual(q)[:n]


def linearise(
    model: ArmModel, q_star: FloatArray, u_star: FloatArray, h: float = 1e-6
) -> tuple[FloatArray, FloatArray]:
    """(A, B) of ẋ = A δx + B δu about x* = [q*, 0], u*, by central differences of
    :func:`flexlink_sim.model.dynamics.dynamics`."""
    N = model.n_coordinates
    x_star = np.concatenate([q_star, np.zeros(N)])

    def f(x: FloatArray, u: FloatArray) -> FloatArray:
        return dynamics(0.0, x, u, model)

    A = np.column_stack(
        [(f(x_star + e, u_star) - f(x_star - e, u_star)) / (2 * h) for e in np.eye(2 * N) * h]
    )
    B = np.column_stack(
        [(f(x_star, u_star + e) - f(x_star, u_star - e)) / (2 * h) for e in np.eye(len(u_star)) * h]
    )
    return A, B


def lqr_design(
    model: ArmModel, theta_d: FloatArray, weights: LQRWeights, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(K, q*, u*, P): the discrete LQR gain ``(n, 2N)`` at set-point ``theta_d``."""
    q_star, u_star = equilibrium(model, np.asarray(theta_d, dtype=float))
    A, B = linearise(model, q_star, u_star)
    two_n, n = B.shape
    block = np.zeros((two_n + n, two_n + n))
    block[:two_n, :two_n], block[:two_n, two_n:] = A, B
    phi = scipy.linalg.expm(block * dt)  # exact zero-order hold
    Ad, Bd = phi[:two_n, :two_n], phi[:two_n, two_n:]
    Q, R = weights.matrices(model.n_links, model.n_coordinates)
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    return K, q_star, u_star, P


class LQRController:
    """LQR on the full state about the set-point (module docstring)."""

    inputs = frozenset({"state"})

    def __init__(self, model: ArmModel, weights: LQRWeights, setpoint: FloatArray, dt: float):
        self.model, self.setpoint, self.dt = model, np.asarray(setpoint, dtype=float), dt
        self.gains = weights

    @property
    def gains(self) -> LQRWeights:
        return self._weights

    @gains.setter
    def gains(self, weights: LQRWeights) -> None:  # new weights: a new design
        self.K, self.q_star, self.u_star, _ = lqr_design(self.model, self.setpoint, weights, self.dt)
        self._weights = weights

    def reset(self) -> None:
        """Nothing to reset: the law has no internal state."""

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if sample.q is None or sample.qd is None:
            raise LawError("lqr needs the full state")
        n = self.model.n_links
        q_ref = self.q_star.copy()
        q_ref[:n] = reference.theta
        qd_ref = np.zeros_like(sample.qd)
        qd_ref[:n] = reference.theta_dot
        dx = np.concatenate([sample.q - q_ref, sample.qd - qd_ref])
        return ControlOutput(self.u_star - self.K @ dx)


def _make_lqr(model: ArmModel, weights: Any, values: Mapping[str, Any]) -> LQRController:
    return LQRController(model, weights, np.array(values["setpoint"]), 1.0 / values["rate_hz"])


LQR = ControllerPlugin(
    name="lqr",
    law=LQRController,
    gains_type=LQRWeights,
    parameters=(
        Param("rate_hz", "float", 1000.0, "control rate the design is discretised at", "Hz", Bound(1.0, 1e5)),
    ),
    make_law=_make_lqr,
)
