"""Inverse-dynamics control of a flexible arm (seed Eqs. 5.5–5.12), generalised.

Partition (5.42) without contact into joint rows (1) and modal rows (2), with the bias
h = F(q, q̇) + G(q):

    M11 θ̈ + M12 v̈ + h1 = τ                                             (5.5)
    M21 θ̈ + M22 v̈ + h2 + D v̇ + K v = 0                                  (5.6)

Eliminating v̈ gives ``S θ̈ + h1 − M12 M22⁻¹ (h2 + D v̇ + K v) = τ`` with the Schur
complement S = M11 − M12 M22⁻¹ M21 (5.8), and the law

    τ = S u0 + h1 − M12 M22⁻¹ (h2 + D v̇ + K v)                            (5.9)
    u0 = θ̈_d − K_d (θ̇ − θ̇_d) − K_p (θ − θ_d)                            (5.10)

makes θ̈ = u0 exactly, i.e. ë + K_d ė + K_p e = 0 (5.12). For the book's constant M
(F = G = 0) this is (5.9) itself.

Erratum (5.9): the printed law reads "− −M12 M22⁻¹ K v", a doubled minus that would
flip the sign of the stiffness compensation; (5.8) fixes it as a single minus. Here
M(q) and h(q, q̇) are those of the model, so the law holds for configuration-dependent
inertia (deluca, single) as well as for (5.86).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws import compiled as kernels
from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py.parameters.table import PerJoint
from flexlink_sim.model.checks import InvalidValueError, gain_vectors
from flexlink_sim.model.dynamics import ArmModel

__all__ = ["PLUGIN", "InverseDynamicsController", "InverseDynamicsGains", "inverse_dynamics_torque"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class InverseDynamicsGains:
    """Diagonal gains of (5.10).

    Attributes:
        kp: K_p per joint [1/s²], shape ``(n,)``, > 0.
        kd: K_d per joint [1/s], shape ``(n,)``, > 0.
    """

    kp: FloatArray = gain(PerJoint((10.5, 15.5), 10.0), "1/s^2", "K_p of (5.10)")
    kd: FloatArray = gain(PerJoint((10.9, 15.0), 10.0), "1/s", "K_d of (5.10)")

    def __post_init__(self) -> None:
        # > 0: the error dynamics (5.12) must be stable
        for name, value in gain_vectors({"kp": self.kp, "kd": self.kd}).items():
            object.__setattr__(self, name, value)


def inverse_dynamics_torque(
    model: ArmModel,
    q: FloatArray,
    qd: FloatArray,
    theta_d: FloatArray,
    theta_d_dot: FloatArray,
    theta_d_ddot: FloatArray,
    gains: InverseDynamicsGains,
) -> FloatArray:
    """Joint torques τ of (5.9)–(5.10) [N·m], shape ``(n,)``.

    Args:
        model: the arm model the controller believes in.
        q, qd: generalised coordinates and rates [θ, v], shape ``(N,)``.
        theta_d, theta_d_dot, theta_d_ddot: reference θ_d [rad], θ̇_d, θ̈_d, shape ``(n,)``.
        gains: K_p, K_d.
    """
    n = model.n_links
    if gains.kp.shape != (n,):
        raise InvalidValueError(f"gains are for {gains.kp.shape[0]} joints, the model has {n}")
    M, h = model.mass_matrix_and_bias(q, qd)
    if np.ndim(q) == 1 and model.compiled is not None:  # the compiled form (flexlink_control.laws.compiled)
        tau: FloatArray = kernels.inverse_dynamics_torque(
            np.ascontiguousarray(M),
            h,
            model.damping,
            model.stiffness,
            q,
            qd,
            theta_d,
            theta_d_dot,
            theta_d_ddot,
            gains.kp,
            gains.kd,
        )
        return tau
    j, m = slice(0, n), slice(n, model.n_coordinates)
    elastic = h[m] + model.damping[m, m] @ qd[m] + model.stiffness[m, m] @ q[m]
    # M22⁻¹ [M21, elastic] in one solve
    sol = np.linalg.solve(M[m, m], np.column_stack([M[m, j], elastic]))
    schur = M[j, j] - M[j, m] @ sol[:, :n]
    u0 = theta_d_ddot - gains.kd * (qd[j] - theta_d_dot) - gains.kp * (q[j] - theta_d)
    return np.asarray(schur @ u0 + h[j] - M[j, m] @ sol[:, n])


class InverseDynamicsController:
    """(5.9)–(5.10) behind the common :class:`~flexlink_control.laws.protocol.Controller` interface."""

    inputs = frozenset({"state"})

    def __init__(self, model: ArmModel, gains: InverseDynamicsGains):
        self.model = model
        self.gains = gains
        kernels.warm_up_law(inverse_dynamics_torque, model, gains)

    def reset(self) -> None:
        """Stateless: nothing to clear."""

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if sample.q is None or sample.qd is None:
            raise LawError("inverse dynamics needs the full state q, q̇")
        r = reference
        tau = inverse_dynamics_torque(
            self.model, sample.q, sample.qd, r.theta, r.theta_dot, r.theta_ddot, self.gains
        )
        return ControlOutput(tau)


PLUGIN = ControllerPlugin(
    name="inverse_dynamics",
    law=InverseDynamicsController,
    gains_type=InverseDynamicsGains,
    make_law=lambda model, gains, values: InverseDynamicsController(model, gains),
)
