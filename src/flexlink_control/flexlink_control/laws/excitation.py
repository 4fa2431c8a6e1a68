"""An identification signal as a controller plugin: a multisine torque on every joint on
top of a joint PD that holds the set-point (pure: no ROS).

    τ_i(t) = K_p,i (θ_d,i − θ_i) + K_d,i (θ̇_d,i − θ̇_i) + r(s) a_i Σ_{k ∈ lines(i)} sin(2π f_k s + φ_ik)

with s = t − t₀, t₀ the first sample after activation.

* The lines f_k are the multiples of ``line_spacing`` in [``f_min``, ``f_max``], dealt to the
  joints in turn: joint i takes lines i, i + n, i + 2n, … Over the common period
  1/``line_spacing`` each joint's excitation is orthogonal to every other's, so a fit can
  tell their effects apart (a "zippered" multisine).
* The phases φ are random, from ``seed``: another seed is another signal with the same
  spectrum (the second bag of a cross-validation).
* The lines of a joint have one amplitude a_i, chosen so that the multisine's RMS is
  ``amplitude[i]`` [N·m] (m lines of random phase: RMS = a_i √(m/2)).
* r(s) fades the signal in over ``ramp`` seconds (a raised cosine): no torque step at the
  start.

The PD keeps the arm near the set-point, so the multisine's low lines do not walk it
away. Its gains and the amplitudes decide how far the arm bends; the shipped experiments
(``experiments/*_identification*.yaml``) are sized to stay inside the small-deflection
model (:mod:`flexlink_sim.model.validity`). The torque the arm got is in ``joint_states``'
effort; that is what an identification uses (:mod:`flexlink_sim.simulation.identification`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.plugins import ControllerPlugin, gain
from flexlink_control.laws.protocol import ControlOutput, Reference, Sample
from flexlink_msgs_py.parameters.table import NONNEGATIVE, Bound

__all__ = ["EXCITATION", "Excitation", "ExcitationGains", "multisine_lines"]

FloatArray = NDArray[np.float64]

#: the most lines a multisine may have over all joints (the law sums them every sample)
MAX_LINES = 2000


def _scalar(default: float | int, units: str, text: str, bound: Bound) -> Any:
    return gain(default, units, text, bound, per_joint=False)


@dataclass(frozen=True)
class ExcitationGains:
    """The multisine (module docstring) and the PD that holds the arm; per joint ``(n,)``."""

    amplitude: FloatArray = gain(0.0, "N m", "RMS torque of the joint's multisine", NONNEGATIVE)
    f_min: float = _scalar(0.2, "Hz", "lowest line of the multisine", Bound(1e-3, 1e3))
    f_max: float = _scalar(4.0, "Hz", "highest line of the multisine", Bound(1e-3, 1e3))
    line_spacing: float = _scalar(
        0.1, "Hz", "spacing of the lines; 1/spacing is the period", Bound(1e-3, 1e2)
    )
    seed: int = _scalar(1, "", "seed of the lines' random phases", Bound(0, 2**31 - 1))
    ramp: float = _scalar(1.0, "s", "fade-in time of the multisine", Bound(0.0, 1e3))
    kp: FloatArray = gain(1.0, "N m/rad", "K_p of the PD that holds the set-point")
    kd: FloatArray = gain(0.5, "N m s/rad", "K_d of the PD that holds the set-point")

    def __post_init__(self) -> None:
        n = self.kp.shape
        if not (self.amplitude.shape == n == self.kd.shape and self.kp.ndim == 1):
            raise ValueError(
                "amplitude, kp, kd must be (n,) alike, got "
                f"{self.amplitude.shape}, {self.kp.shape}, {self.kd.shape}"
            )
        if not self.f_min < self.f_max:
            raise ValueError(f"f_min must be below f_max, got {self.f_min} and {self.f_max} Hz")
        lines = multisine_lines(self.f_min, self.f_max, self.line_spacing)
        if lines.size < self.kp.size:
            raise ValueError(
                f"{lines.size} line(s) of {self.line_spacing} Hz in [{self.f_min}, {self.f_max}] Hz "
                f"for {self.kp.size} joints: each joint needs one at least (a finer line_spacing)"
            )
        if lines.size > MAX_LINES:
            raise ValueError(f"{lines.size} lines: at most {MAX_LINES} (a coarser line_spacing)")


def multisine_lines(f_min: float, f_max: float, spacing: float) -> FloatArray:
    """The multiples of ``spacing`` in [f_min, f_max] [Hz], increasing ``(m,)``."""
    first = int(np.ceil(f_min / spacing - 1e-9))
    last = int(np.floor(f_max / spacing + 1e-9))
    return np.arange(first, last + 1, dtype=float) * spacing


class Excitation:
    """The multisine on a PD hold (module docstring)."""

    inputs = frozenset({"joints"})

    def __init__(self, gains: ExcitationGains):
        self._t0: float | None = None
        self.gains = gains

    @property
    def gains(self) -> ExcitationGains:
        return self._gains

    @gains.setter
    def gains(self, gains: ExcitationGains) -> None:  # new gains: new lines, the same t₀
        n = gains.kp.size
        lines = multisine_lines(gains.f_min, gains.f_max, gains.line_spacing)
        rng = np.random.default_rng(gains.seed)
        phases = rng.uniform(0.0, 2.0 * np.pi, lines.size)
        joint = np.arange(lines.size) % n
        count = np.bincount(joint, minlength=n)
        #: every line: its joint, angular frequency [rad/s], phase [rad] and amplitude [N·m]
        self.joint = joint
        self.omega = 2.0 * np.pi * lines
        self.phase = phases
        self.line_amplitude = gains.amplitude[joint] / np.sqrt(count[joint] / 2.0)
        self._gains = gains

    def reset(self) -> None:
        """The signal starts again (its fade-in too) at the next sample."""
        self._t0 = None

    def signal(self, s: float) -> FloatArray:
        """The multisine torque ``(n,)`` [N·m] at s [s] after the start, faded in."""
        ramp = self._gains.ramp
        fade = 1.0 if s >= ramp else 0.5 - 0.5 * np.cos(np.pi * max(s, 0.0) / ramp)
        waves = self.line_amplitude * np.sin(self.omega * s + self.phase)
        return np.asarray(fade * np.bincount(self.joint, weights=waves, minlength=self._gains.kp.size))

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if self._t0 is None:
            self._t0 = sample.t
        g = self._gains
        pd = g.kp * (reference.theta - sample.theta) + g.kd * (reference.theta_dot - sample.theta_dot)
        u = self.signal(sample.t - self._t0)
        return ControlOutput(pd + u, {"excitation": u})


EXCITATION = ControllerPlugin(name="excitation", law=Excitation, gains_type=ExcitationGains)
