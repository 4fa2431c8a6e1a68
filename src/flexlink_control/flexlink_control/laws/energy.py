"""Energy-based (model-free) control of a flexible arm (seed §5.2.3, Eq. 5.23).

    T_i = −K_pi (θ_i − θ_di) − K_di θ̇_i − K_i w″_i(x, t) I_i(t),
    I_i(t) = ∫₀ᵗ θ̇_i(s) w″_i(x, s) ds

with w″_i the measured strain (curvature) of link i at a gauge (the seed uses the base,
x = 0). Decentralised: joint i uses only θ_i, θ̇_i and link i's strain.

Errata, both fixed by the stability proof (5.24–5.28), which needs
V̇ = −Σ K_di θ̇_i² (tests check V̇ ≤ 0 along a simulated run):
* the damping term is printed −K_di θ_i(t); it must act on θ̇_i;
* the strain term is printed "− −K_i w″ ∫ …", a doubled minus (as in 5.9); with a
  plus sign V̇ would gain +2 Σ K_i w″_i I_i θ̇_i, of either sign.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py import names
from flexlink_msgs_py.parameters.table import Param, PerJoint
from flexlink_sim.model.checks import gain_vectors

__all__ = ["PLUGIN", "EnergyController", "EnergyGains"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EnergyGains:
    """K_p [N·m/rad], K_d [N·m·s/rad], K_i [N·m³/rad] per joint, shape ``(n,)``, all > 0
    (w″ is a curvature [1/m] and I_i = ∫θ̇_i w″_i ds [rad/m], so K_i w″ I_i is in N·m)."""

    kp: FloatArray = gain(PerJoint((1.9, 5.6), 1.0), "N m/rad", "K_p of (5.23)")
    kd: FloatArray = gain(PerJoint((7.2, 23.3), 1.0), "N m s/rad", "K_d of (5.23)")
    ki: FloatArray = gain(PerJoint((0.1,)), "N m^3/rad", "K_i of (5.23)")

    def __post_init__(self) -> None:
        for name, value in gain_vectors({"kp": self.kp, "kd": self.kd, "ki": self.ki}).items():
            object.__setattr__(self, name, value)


class EnergyController:
    """(5.23) with its integral state I (trapezoidal in the sample times).

    Call :meth:`torque` once per sample; :meth:`reset` clears the integral (done when the
    controller is (re)activated, so it starts from the current state).
    """

    inputs = frozenset({"joints", "strain"})

    def __init__(self, gains: EnergyGains):
        self.gains = gains
        self.integral = np.zeros_like(gains.kp)
        self._last: tuple[float, FloatArray] | None = None  # (t, θ̇ w″) of the last sample

    def reset(self) -> None:
        self.integral = np.zeros_like(self.gains.kp)
        self._last = None

    def torque(
        self, t: float, theta: FloatArray, theta_dot: FloatArray, strain: FloatArray, theta_d: FloatArray
    ) -> FloatArray:
        """Joint torques [N·m] at time t [s] from θ, θ̇, the base strain w″ [1/m], θ_d, each ``(n,)``."""
        product = np.asarray(theta_dot, dtype=float) * np.asarray(strain, dtype=float)
        if self._last is not None:
            t0, p0 = self._last
            if t < t0:
                raise LawError(f"time went backwards ({t} < {t0}); reset the controller")
            self.integral = self.integral + 0.5 * (t - t0) * (p0 + product)
        self._last = (t, product)
        g = self.gains
        return np.asarray(-g.kp * (theta - theta_d) - g.kd * theta_dot - g.ki * strain * self.integral)

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        """The common interface: uses θ, θ̇, the strain and θ_d only (a set-point law)."""
        if sample.strain is None:
            raise LawError("the energy-based law needs the measured strain")
        tau = self.torque(sample.t, sample.theta, sample.theta_dot, sample.strain, reference.theta)
        return ControlOutput(tau, {"strain_integral": self.integral.copy()})


PLUGIN = ControllerPlugin(
    name="energy",
    law=EnergyController,
    gains_type=EnergyGains,
    parameters=(
        Param(
            "strain_gauges",
            "str_list",
            lambda s: names.gauge_names(range(s["n"])),
            "strain gauge used for each joint (names on the strain topic)",
            length="n",
            default_text="[link1_gauge0, link2_gauge0, …]",
        ),
    ),
    strain_gauges="strain_gauges",
)
