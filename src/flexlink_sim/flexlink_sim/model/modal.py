"""Modes of the assembled arm: natural frequencies and damping ratios of the linearised
dynamics (5.42) about a configuration, with the joints locked or free, and about a steady
rotation of joint 1.

The per-link frequencies a preset's mode shapes come from
(:meth:`flexlink_sim.model.dynamics.ArmModel.link_frequencies_hz`) are those of each link alone,
clamped at its joint with the distal links as a rigid tip load. The arm's own modes
couple the links, and the modal damping D = 2ζωρL of each link's modes is not modal for
the assembled arm; this module gives what the arm has.

* **Joints locked** (the motors hold θ; with ``spin_rate`` Ω, θ₁ = Ω t and the other
  joints held): the v rows of (5.42) with θ̈ = 0,
  ``M_vv v̈ + h_v(q, q̇) + D v̇ + K v = 0``, linearised about the steady deflection v* at
  which they balance (v* = 0 for a straight arm). The Coriolis and centrifugal vector h
  enters the linearisation, so the spin softening of the linear-deformation model and
  the centrifugal stiffening of ``geometric_stiffness`` show here.
* **Joints free** (zero torque change; at rest): ``M δq̈ + D δq̇ + K_eff δq = 0``,
  K_eff = ∂(G + K q)/∂q. Without gravity the joints have no stiffness: their rigid-body
  motion is condensed out exactly (θ̈ = −M_θθ⁻¹ M_θv v̈), which leaves the flexible modes
  of the free arm.

Frequencies are natural ones, |λ|/2π, of each complex pair λ; ζ = −Re λ / |λ|. A real
eigenvalue > 0 (divergence) or a pair with Re λ > 0 (flutter) is reported as unstable with
its growth rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.model.dynamics import ArmModel

__all__ = ["ModalAnalysisError", "ModalResult", "free_joint_modes", "locked_joint_modes", "static_deflection"]

FloatArray = NDArray[np.float64]

#: central-difference step of the linearisation [rad, or the modal coordinate's unit]
_STEP = 1e-6


class ModalAnalysisError(ValueError):
    """The arm has no steady state to linearise about (e.g. it buckles at that spin rate)."""


@dataclass(frozen=True)
class ModalResult:
    """Modes of the linearised arm.

    Attributes:
        joints: ``"locked"`` or ``"free"``.
        spin_rate: θ̇₁ of the steady rotation [rad/s] (0 at rest).
        frequencies_hz: natural frequencies of the oscillatory modes, ascending [Hz].
        damping_ratios: ζ of each of them [-].
        unstable_growth_rates: Re λ > 0 of the modes that grow [1/s] (empty if stable).
        static_deflection: v* the linearisation is about, shape ``(N − n,)``.
    """

    joints: str
    spin_rate: float
    frequencies_hz: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    unstable_growth_rates: tuple[float, ...]
    static_deflection: tuple[float, ...]

    @property
    def stable(self) -> bool:
        return not self.unstable_growth_rates

    def to_json(self) -> dict[str, Any]:
        return {
            "joints": self.joints,
            "spin_rate_rad_s": self.spin_rate,
            "frequencies_hz": list(self.frequencies_hz),
            "damping_ratios": list(self.damping_ratios),
            "unstable_growth_rates_1_s": list(self.unstable_growth_rates),
            "stable": self.stable,
        }


def _classify(eigenvalues: NDArray[Any], joints: str, spin_rate: float, v_star: FloatArray) -> ModalResult:
    lam = np.asarray(eigenvalues, dtype=complex)
    scale = max(1.0, float(np.abs(lam).max(initial=0.0)))
    pairs = lam[lam.imag > 1e-9 * scale]
    real = lam[np.abs(lam.imag) <= 1e-9 * scale].real
    order = np.argsort(np.abs(pairs))
    pairs = pairs[order]
    growing = sorted(
        [float(x) for x in real if x > 1e-9 * scale]
        + [float(p.real) for p in pairs if p.real > 1e-9 * scale],
        reverse=True,
    )
    return ModalResult(
        joints=joints,
        spin_rate=float(spin_rate),
        frequencies_hz=tuple(float(abs(p)) / (2 * math.pi) for p in pairs),
        damping_ratios=tuple(float(-p.real / abs(p)) for p in pairs),
        unstable_growth_rates=tuple(growing),
        static_deflection=tuple(float(x) for x in v_star),
    )


def _steady_deflection(residual: Any, v0: FloatArray) -> FloatArray:
    if not np.any(residual(v0)):
        return v0
    from scipy.optimize import root  # here: a node that never needs it starts ~0.4 s sooner

    sol = root(residual, v0, method="hybr", tol=1e-14)
    r = residual(sol.x)
    if (
        not sol.success
        or not np.all(np.isfinite(r))
        or np.abs(r).max() > 1e-9 * max(1.0, np.abs(sol.x).max())
    ):
        raise ModalAnalysisError(f"no steady deflection to linearise about ({sol.message})")
    return np.asarray(sol.x, dtype=float)


def locked_joint_modes(
    model: ArmModel, theta: FloatArray | None = None, spin_rate: float = 0.0
) -> ModalResult:
    """Modes with the joints held at ``theta`` ``(n,)`` [rad] (default 0) while joint 1
    turns at ``spin_rate`` [rad/s].

    Raises:
        ModalAnalysisError: no steady deflection exists (the arm buckles or diverges).
        ValueError: ``theta`` has the wrong length or a value is not finite.
    """
    n, N = model.n_links, model.n_coordinates
    nv = N - n
    th = _angles(model, theta)
    if not math.isfinite(spin_rate):
        raise ValueError(f"spin rate must be finite, got {spin_rate}")

    def state(v: FloatArray, vd: FloatArray) -> tuple[FloatArray, FloatArray]:
        q = np.concatenate([th, v])
        qd = np.zeros(N)
        qd[0] = spin_rate
        qd[n:] = vd
        return q, qd

    def residual(v: FloatArray) -> FloatArray:
        q, qd = state(v, np.zeros(nv))
        _, h = model.mass_matrix_and_bias(q, qd)
        return np.asarray((h + model.damping @ qd + model.stiffness @ q)[n:], dtype=float)

    v_star = _steady_deflection(residual, np.zeros(nv))

    def flow(z: FloatArray) -> FloatArray:
        q, qd = state(z[:nv], z[nv:])
        M, h = model.mass_matrix_and_bias(q, qd)
        rhs = -h - model.damping @ qd - model.stiffness @ q
        return np.concatenate([z[nv:], np.linalg.solve(M[n:, n:], rhs[n:])])

    z0 = np.concatenate([v_star, np.zeros(nv)])
    A = _jacobian(flow, z0)
    return _classify(np.linalg.eigvals(A), "locked", spin_rate, v_star)


def _static_load(model: ArmModel) -> Any:
    """q ↦ G(q) + K q: the generalised forces that hold the arm still at q."""

    def load(q: FloatArray) -> FloatArray:
        return np.asarray(model.gravity(q) + model.stiffness @ q, dtype=float)

    return load


def static_deflection(model: ArmModel, theta: FloatArray | None = None) -> FloatArray:
    """The modal coordinates v* ``(N − n,)`` of the arm at rest at joint angles ``theta``
    ``(n,)`` [rad] (default 0): the modal rows of G(q) + K q are zero there (zero
    without gravity).

    Raises:
        ModalAnalysisError: no static deflection balances gravity there.
        ValueError: ``theta`` has the wrong length or a value is not finite.
    """
    n, N = model.n_links, model.n_coordinates
    th = _angles(model, theta)
    load = _static_load(model)
    return _steady_deflection(lambda v: load(np.concatenate([th, v]))[n:], np.zeros(N - n))


def free_joint_modes(model: ArmModel, theta: FloatArray | None = None) -> ModalResult:
    """Modes of the arm at rest at ``theta`` ``(n,)`` [rad] (default 0) with the joint
    torques held at the values that keep it there (zero without gravity).

    Raises:
        ModalAnalysisError: no static deflection balances gravity there.
        ValueError: ``theta`` has the wrong length or a value is not finite.
    """
    n = model.n_links
    th = _angles(model, theta)
    load = _static_load(model)
    v_star = static_deflection(model, th)
    q_star = np.concatenate([th, v_star])
    K_eff = _jacobian(load, q_star)
    M = model.mass_matrix(q_star)
    D = model.damping
    if not np.any(K_eff[:n]) and not np.any(K_eff[:, :n]) and not np.any(D[:n]) and not np.any(D[:, :n]):
        # rigid-body joint motion condensed out: θ̈ = −M_θθ⁻¹ M_θv v̈
        M = M[n:, n:] - M[n:, :n] @ np.linalg.solve(M[:n, :n], M[:n, n:])
        K_eff, D = K_eff[n:, n:], D[n:, n:]
    size = M.shape[0]
    A = np.zeros((2 * size, 2 * size))
    A[:size, size:] = np.eye(size)
    A[size:, :size] = -np.linalg.solve(M, K_eff)
    A[size:, size:] = -np.linalg.solve(M, D)
    return _classify(np.linalg.eigvals(A), "free", 0.0, v_star)


def _angles(model: ArmModel, theta: FloatArray | None) -> FloatArray:
    n = model.n_links
    th = np.zeros(n) if theta is None else np.asarray(theta, dtype=float).ravel()
    if th.shape != (n,):
        raise ValueError(f"joint angles need {n} values, got {th.size}")
    if not np.all(np.isfinite(th)):
        raise ValueError(f"joint angles must be finite, got {th.tolist()}")
    return th


def _jacobian(f: Any, x0: FloatArray) -> FloatArray:
    """∂f/∂x at x0 by central differences, shape ``(len(f(x0)), len(x0))``."""
    columns = []
    for e in np.eye(x0.size):
        columns.append((f(x0 + _STEP * e) - f(x0 - _STEP * e)) / (2 * _STEP))
    return np.array(columns).T
