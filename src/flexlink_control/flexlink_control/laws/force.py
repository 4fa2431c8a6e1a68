"""Force control against a compliant surface (seed §5.2.4.3, Eqs. 5.47, 5.55–5.59).

The surface (5.47) pushes back with F = K_e η ηᵀ (p − p_e) when the tip penetrates. For a
desired normal force F_d the tip must reach the depth ηᵀ(p_d − p_e) = F_d / K_e (5.55).
The law runs the inverse kinematics (5.58) once (or ``ik_iterations`` times) per sample
to find θ_d, v_d with k(θ_d, v_d) = p_d, and applies the PD + feedforward law (5.57)

    T = K_1 (θ_d − θ) − K_2 θ̇ + J_θᵀ(θ_d, v_d) η F_d.

At rest with θ = θ_d, v = v_d, the tip sits at p_d, the surface force is exactly F_d and
both rows of (5.42) balance: T = J_θᵀ η F_d and K v_d = −J_vᵀ η F_d.

Errata and deviations, each checked by the tests:
* (5.57) prints "+ K_2 θ̇": with K_2 > 0 that is negative damping. The damping term is
  −K_2 θ̇, as in every PD law of the chapter.
* (5.59) sets v_d(k+1) = −K⁻¹ K_e J_vn [p_n(k) − p_en] with the penetration of the
  iterate itself. When the surface is much stiffer than the link (deluca, K_e = 1000
  N/m: the loop gain K_e ηᵀJ_v K⁻¹ J_vᵀη is 42.9 at the force run's start pose
  (0.8, −1.6) and 28.8 at its contact fixed point), that fixed-point iteration
  diverges. At the solution the penetration is F_d / K_e (5.55), so we use
  v_d = −K⁻¹ J_vᵀ(θ_d, v_d) η F_d, the same fixed point, contracting.
* (5.49)–(5.53): (5.49)'s middle expression repeats the force term, and the J_f of
  (5.51) has mismatched K_e and K⁻¹ factors and differentiates p_e (a constant) instead
  of p; in (5.53) K⁻¹ K_e J_v J_f multiplies a (2×N) by an (N×N) matrix from the wrong
  side. With v_d given by F_d, v_d depends on θ_d only through J_v(θ_d), so the IK
  uses J_p = J_θ (the fixed point is the same; only the convergence rate differs).

Approach phase (not in the seed, which starts in contact): the IK target moves from the
tip's position at activation to the contact point on the surface at ``approach_speed``,
without feedforward; when the measured tip is within ``contact_tolerance`` of the
surface, the target becomes p_d and the feedforward is switched on (and stays on).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py import topics
from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Bound, Param, ParameterError, PerJoint
from flexlink_sim.model.checks import InvalidValueError, check_scalars, gain_vectors
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import ArmModel

__all__ = ["APPROACH", "CONTACT", "PLUGIN", "ForceController", "ForceGains", "make_force_law"]

FloatArray = NDArray[np.float64]
APPROACH, CONTACT = 0, 1
#: the valid range of each scalar gain (its parameter's bound, and the gains' own check)
_BOUNDS: dict[str, Bound] = {
    "ik_gain": POSITIVE,
    "ik_iterations": Bound(1, 1000),
    "approach_speed": POSITIVE,
    "contact_tolerance": NONNEGATIVE,
}


@dataclass(frozen=True)
class ForceGains:
    """Gains of (5.57) and of the inverse kinematics (5.58).

    Attributes:
        k1: K_1 per joint [N·m/rad], ``(n,)``, > 0.
        k2: K_2 per joint [N·m·s/rad], ``(n,)``, > 0 (applied as −K_2 θ̇).
        ik_gain: K_P of (5.56)/(5.58) [1/(m²·s)], > 0; the iteration is stable while
            T_s · ik_gain · σ_max(J_θ)² < 2.
        ik_iterations: IK iterations per sample, ≥ 1 (the seed: 1).
        approach_speed: speed of the IK target during the approach [m/s], > 0.
        contact_tolerance: distance to the surface that counts as contact [m], ≥ 0.
    """

    k1: FloatArray = gain(PerJoint((2.0, 0.5), 1.0), "N m/rad", "K_1 of (5.57)")
    k2: FloatArray = gain(PerJoint((0.5, 0.05), 0.1), "N m s/rad", "K_2 of (5.57), as −K_2 θ̇")
    ik_gain: float = gain(
        200.0,
        "1/(m^2 s)",
        "K_P of the inverse kinematics (5.58)",
        _BOUNDS["ik_gain"],
        per_joint=False,
        field_default=200.0,
    )
    ik_iterations: int = gain(
        1,
        "",
        "inverse-kinematics iterations per sample",
        _BOUNDS["ik_iterations"],
        per_joint=False,
        field_default=1,
    )
    approach_speed: float = gain(
        0.05,
        "m/s",
        "speed of the approach to the surface",
        _BOUNDS["approach_speed"],
        per_joint=False,
        field_default=0.05,
    )
    contact_tolerance: float = gain(
        1e-3,
        "m",
        "distance that counts as contact",
        _BOUNDS["contact_tolerance"],
        per_joint=False,
        field_default=1e-3,
    )
    #: the valid range of each scalar: the fields' parameters are declared with the same
    SCALAR_BOUNDS: ClassVar[dict[str, Bound]] = _BOUNDS

    def __post_init__(self) -> None:
        for name, value in gain_vectors({"k1": self.k1, "k2": self.k2}).items():
            object.__setattr__(self, name, value)
        check_scalars(self, self.SCALAR_BOUNDS)


class ForceController:
    """(5.55)–(5.59) with an approach phase, behind the common interface.

    Args:
        model: the arm model the controller believes in (kinematics and modal stiffness K).
        surface: the surface it believes in (p_e, η, K_e).
        gains: see :class:`ForceGains`.
        dt: the sampling period T_s of (5.58) [s].
        force: the desired normal force F_d [N], ≥ 0.
        target: the contact point on the surface [m] ``(2,)``, projected onto it; ``None``:
            the projection of the tip's position at activation.
    """

    inputs = frozenset({"state"})

    def __init__(
        self,
        model: ArmModel,
        surface: ContactSurface,
        gains: ForceGains,
        dt: float,
        force: float = 0.0,
        target: FloatArray | None = None,
    ):
        if gains.k1.shape != (model.n_links,):
            raise InvalidValueError(
                f"gains are for {gains.k1.shape[0]} joints, the model has {model.n_links}"
            )
        if not (np.isfinite(dt) and dt > 0.0):
            raise InvalidValueError(f"dt must be > 0, got {dt}")
        self.model = model
        self.surface = surface
        self.gains = gains
        self.dt = float(dt)
        self._n = model.n_links
        self._stiffness = model.stiffness[self._n :, self._n :]
        self.force = 0.0
        self.set_force(force)
        self._target_param = None if target is None else np.asarray(target, dtype=float)
        self.reset()

    def set_force(self, force: float) -> None:
        """Change F_d [N]; the surface cannot pull, so F_d ≥ 0."""
        if not (np.isfinite(force) and force >= 0.0):
            raise InvalidValueError(f"the desired force must be finite and >= 0, got {force}")
        self.force = float(force)

    def set_force_reference(self, force: FloatArray) -> None:
        """F_d from a desired contact force ``(2,)`` [N]: its normal component."""
        normal = float(self.surface.unit_normal @ np.asarray(force, dtype=float))
        if normal < 0.0:
            raise InvalidValueError(f"the surface cannot pull: normal force {normal:g} N < 0")
        self.set_force(normal)

    def reset(self) -> None:
        """Back to the approach phase; the IK restarts from the next sample's state."""
        self.phase = APPROACH
        self.theta_d: FloatArray | None = None
        self.v_d = np.zeros(self.model.n_coordinates - self._n)
        self._start: tuple[float, FloatArray] | None = None  # (t, tip) at activation
        self.target: FloatArray | None = None

    def _on_surface(self, p: FloatArray) -> FloatArray:
        eta = self.surface.unit_normal
        return np.asarray(p - eta * float(eta @ (p - self.surface.point)))

    def desired_tip(self, t: float) -> FloatArray:
        """The IK target at time t [s]: on the approach path, or p_d of (5.55) in contact."""
        assert self._start is not None
        assert self.target is not None
        if self.phase == CONTACT:
            return np.asarray(self.target + self.surface.unit_normal * self.force / self.surface.stiffness)
        t0, p0 = self._start
        path = self.target - p0
        length = float(np.linalg.norm(path))
        if length == 0.0:
            return self.target
        return np.asarray(p0 + path * min(1.0, self.gains.approach_speed * (t - t0) / length))

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        """Torques from the measured/estimated state; ``reference`` is not used (F_d is)."""
        if sample.q is None:
            raise LawError("force control needs the full state q")
        n, g = self._n, self.gains
        model = self.model
        p_tip = model.tip(sample.q)[0]
        if self.theta_d is None:
            self.theta_d = np.array(sample.theta, dtype=float)
            self._start = (sample.t, p_tip)
            base = p_tip if self._target_param is None else self._target_param
            self.target = self._on_surface(base)
        if self.phase == APPROACH and self.surface.penetration(p_tip) >= -g.contact_tolerance:
            self.phase = CONTACT
        p_d = self.desired_tip(sample.t)
        eta = self.surface.unit_normal
        f_n = self.force if self.phase == CONTACT else 0.0
        theta_d, v_d = self.theta_d, self.v_d
        for _ in range(g.ik_iterations):
            p, J = model.tip(np.concatenate([theta_d, v_d]))
            theta_d = theta_d + self.dt * g.ik_gain * (J[:, :n].T @ (p_d - p))  # (5.58)
            v_d = np.asarray(-np.linalg.solve(self._stiffness, J[:, n:].T @ eta) * f_n)  # (5.59), corrected
        self.theta_d, self.v_d = theta_d, v_d
        J_theta = model.tip(np.concatenate([theta_d, v_d]))[1][:, :n]
        tau = g.k1 * (theta_d - sample.theta) - g.k2 * sample.theta_dot + J_theta.T @ eta * f_n  # (5.57)
        return ControlOutput(
            np.asarray(tau),
            {"theta_d": theta_d.copy(), "p_d": p_d, "phase": np.array([float(self.phase)])},
        )


def make_force_law(model: ArmModel, gains: ForceGains, values: Mapping[str, Any]) -> ForceController:
    """The law from the node's parameter values: the surface it believes in
    (``contact_point``, ``contact_normal``, ``contact_stiffness``: the simulator's),
    ``force_setpoint``, ``contact_target`` and the sampling rate ``rate_hz``."""
    target = values["contact_target"]
    if len(target) not in (0, 2):
        raise ParameterError(f"parameter 'contact_target' must be [] or 2 numbers, got {target!r}")
    surface = ContactSurface(
        np.array(values["contact_point"]), np.array(values["contact_normal"]), values["contact_stiffness"]
    )
    dt = 1.0 / values["rate_hz"]
    return ForceController(
        model, surface, gains, dt, values["force_setpoint"], np.array(target) if target else None
    )


PLUGIN = ControllerPlugin(
    name="force",
    law=ForceController,
    gains_type=ForceGains,
    parameters=(
        Param(
            "force_setpoint",
            "float",
            0.5,
            "desired normal force F_d (force_reference overrides it)",
            "N",
            NONNEGATIVE,
            dynamic=True,
        ),
        Param(
            "contact_point",
            "float_list",
            (0.6, 0.0),
            "a point p_e of the surface (the simulator's)",
            "m",
            length=2,
        ),
        Param("contact_normal", "float_list", (1.0, 0.0), "inward normal η of the surface", length=2),
        Param("contact_stiffness", "float", 1000.0, "surface stiffness K_e", "N/m", ContactSurface.STIFFNESS),
        Param(
            "contact_target",
            "float_list",
            (),
            "contact point on the surface; [] = the point nearest the tip at activation",
            "m",
        ),
        Param("rate_hz", "float", 1000.0, "sampling rate T_s⁻¹ of (5.58)", "Hz", Bound(1.0, 1e5)),
    ),
    make_law=make_force_law,
    setters={"force_setpoint": "set_force"},
    references={topics.FORCE_REFERENCE: "set_force_reference"},
)
