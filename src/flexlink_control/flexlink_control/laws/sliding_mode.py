"""Sliding-mode control of a flexible arm's joints (seed §5.3.2, Eqs. 5.64–5.78).

With N = M⁻¹ and h = F + G, (5.42) gives the joint accelerations

    θ̈ = f(x) + g(x) u,   g = N11,   f = N[joints, :] (−h − D q̇ − K q),

(5.63–5.66 in general form: the seed sets F₂ = G₂ = 0 "without loss of generality",
which the configuration-dependent model does not allow). With e = θ − θ_d, the
sliding surfaces s = ė + Λ e (5.69) and the law (5.71)

    u = g⁻¹ (θ̈_d − f̂ − Λ (θ̇ − θ̇_d) − k ∘ switch(s)),   k = ΔF + η  (5.78)

give ṡ = f − f̂ − k ∘ switch(s), so s_i ṡ_i ≤ −η_i |s_i| (5.70) whenever |f_i − f̂_i| ≤ ΔF_i
and switch = sign. ``boundary: sat`` or ``tanh`` replaces sign(s) by sat(s/φ) or tanh(s/φ)
against chattering (the condition then holds outside |s| < φ). Note g = N11 is the
inverse of the Schur complement M11 − M12 M22⁻¹ M21, as in inverse dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws import compiled as kernels
from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py.parameters.table import POSITIVE, Bound, PerJoint
from flexlink_sim.model.checks import InvalidValueError, check_scalars, gain_bound, gain_vectors
from flexlink_sim.model.dynamics import ArmModel, joint_dynamics
from flexlink_sim.model.expansion import cholesky_solve

__all__ = [
    "BOUNDARIES",
    "PLUGIN",
    "SlidingModeController",
    "SlidingModeGains",
    "SlidingModeOutput",
    "sliding_mode_torque",
]

FloatArray = NDArray[np.float64]
BOUNDARIES = ("sign", "sat", "tanh")
#: ΔF may be 0 (an exact model); Λ and η must be > 0; φ > 0: the parameters' bounds and the
#: gains' own check
_NONNEGATIVE = frozenset({"delta_f"})
_SCALAR_BOUNDS: dict[str, Bound] = {"phi": POSITIVE}


@dataclass(frozen=True)
class SlidingModeGains:
    """Λ [1/s], η [rad/s²], ΔF [rad/s²] per joint, ``(n,)``; boundary layer and its width φ [rad/s]."""

    lam: FloatArray = gain(PerJoint((2.0,)), "1/s", "Λ of the surfaces s = ė + Λ e (5.69)")
    eta: FloatArray = gain(PerJoint((1.0,)), "rad/s^2", "η of the reaching condition (5.70)")
    delta_f: FloatArray = gain(
        PerJoint((0.0,)), "rad/s^2", "ΔF, bound on |f − f̂| (5.77)", gain_bound("delta_f", _NONNEGATIVE)
    )
    # the node's default is the boundary layer; gains built in code default to (5.71)'s sign
    boundary: str = gain(
        "sat", "", "switching function", per_joint=False, choices=BOUNDARIES, field_default="sign"
    )
    phi: float = gain(
        0.05,
        "rad/s",
        "boundary-layer width φ (sat, tanh)",
        _SCALAR_BOUNDS["phi"],
        per_joint=False,
        field_default=0.05,
    )
    NONNEGATIVE_GAINS: ClassVar[frozenset[str]] = _NONNEGATIVE
    SCALAR_BOUNDS: ClassVar[dict[str, Bound]] = _SCALAR_BOUNDS

    def __post_init__(self) -> None:
        gains = {"lam": self.lam, "eta": self.eta, "delta_f": self.delta_f}
        for name, value in gain_vectors(gains, nonnegative=self.NONNEGATIVE_GAINS).items():
            object.__setattr__(self, name, value)
        if self.boundary not in BOUNDARIES:
            raise InvalidValueError(f"boundary must be one of {BOUNDARIES}, got {self.boundary!r}")
        check_scalars(self, self.SCALAR_BOUNDS)

    @property
    def k(self) -> FloatArray:
        """Switching gains k = ΔF + η (5.78)."""
        return np.asarray(self.delta_f + self.eta)

    def switch(self, s: FloatArray) -> FloatArray:
        if self.boundary == "sign":
            return np.sign(s)
        if self.boundary == "sat":
            return np.clip(s / self.phi, -1.0, 1.0)
        return np.tanh(s / self.phi)


@dataclass(frozen=True)
class SlidingModeOutput:
    """Torque τ [N·m], surfaces s [rad/s], model terms f̂ [rad/s²] and g [1/(kg·m²)]."""

    tau: FloatArray
    s: FloatArray
    f_hat: FloatArray
    g: FloatArray


def sliding_mode_torque(
    model: ArmModel,
    q: FloatArray,
    qd: FloatArray,
    theta_d: FloatArray,
    theta_d_dot: FloatArray,
    theta_d_ddot: FloatArray,
    gains: SlidingModeGains,
) -> SlidingModeOutput:
    """(5.71) at the state (q, q̇) (estimated or true), shapes as in inverse dynamics; a
    batch of B arms takes q, q̇ ``(N, B)`` and gives τ, s, f̂ ``(n, B)`` and g ``(n, n, B)``
    (the reference and gains are shared)."""
    n = model.n_links
    if gains.lam.shape != (n,):
        raise InvalidValueError(f"gains are for {gains.lam.shape[0]} joints, the model has {n}")
    f_hat, g = joint_dynamics(model, q, qd)
    if q.ndim == 1 and model.compiled is not None:  # the compiled form (flexlink_control.laws.compiled)
        tau, s = kernels.sliding_mode_torque(
            f_hat,
            g,
            q,
            qd,
            theta_d,
            theta_d_dot,
            theta_d_ddot,
            gains.lam,
            gains.k,
            kernels.BOUNDARY_CODES[gains.boundary],
            float(gains.phi),
        )
        return SlidingModeOutput(tau=tau, s=s, f_hat=f_hat, g=g)
    column = (slice(None),) + (None,) * (q.ndim - 1)  # per-joint vectors against (n[, B])
    lam, k = gains.lam[column], gains.k[column]
    e, e_dot = q[:n] - theta_d[column], qd[:n] - theta_d_dot[column]
    s = e_dot + lam * e
    v = theta_d_ddot[column] - f_hat - lam * e_dot - k * gains.switch(s)
    tau = np.linalg.solve(g, v) if g.ndim == 2 else cholesky_solve(g, v)
    return SlidingModeOutput(tau=np.asarray(tau), s=np.asarray(s), f_hat=f_hat, g=g)


class SlidingModeController:
    """(5.71) behind the common interface; its terms are the surfaces s and the model's f̂."""

    inputs = frozenset({"state"})

    def __init__(self, model: ArmModel, gains: SlidingModeGains):
        self.model = model
        self.gains = gains
        kernels.warm_up_law(sliding_mode_torque, model, gains)

    def reset(self) -> None:
        """Stateless: nothing to clear."""

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if sample.q is None or sample.qd is None:
            raise LawError("sliding-mode control needs the full state q, q̇")
        r = reference
        out = sliding_mode_torque(
            self.model, sample.q, sample.qd, r.theta, r.theta_dot, r.theta_ddot, self.gains
        )
        return ControlOutput(out.tau, {"s": out.s, "f_hat": out.f_hat})


PLUGIN = ControllerPlugin(
    name="sliding_mode",
    law=SlidingModeController,
    gains_type=SlidingModeGains,
    make_law=lambda model, gains, values: SlidingModeController(model, gains),
)
