"""Input shaping of a joint reference: zero-vibration shapers designed from the arm's modes
(pure: no ROS).

A shaper is a sequence of impulses (A_i, t_i), Σ A_i = 1, t_1 = 0. The shaped reference
is the convolution r_s(t) = Σ A_i r(t − t_i) (its rates likewise), so a move still ends
where it was going, t_N later. For a mode of natural frequency ω and damping ratio ζ,
with K = exp(−ζπ/√(1 − ζ²)) and the damped half period T/2 = π/(ω√(1 − ζ²)) (Singer &
Seering 1990; Singhose, Seering & Singer 1994):

* ``zv``: A = [1, K]/(1 + K) at [0, T/2]: no residual vibration at (ω, ζ);
* ``zvd``: A = [1, 2K, K²]/(1 + K)² at [0, T/2, T]: also zero slope of the residual
  in ω there, so robust to a mis-estimated frequency;
* ``zvdd``: A = [1, 3K, 3K², K³]/(1 + K)³ at [0, T/2, T, 3T/2]: zero second derivative
  too, the most robust of the three.

A shaper for several modes is the convolution of one per mode. The price is time: the
shaped move is longer by t_N (T/2, T, 3T/2 of each mode, summed).
:func:`residual_vibration` is the closed-form percentage residual of a shaper on a mode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.protocol import Reference
from flexlink_msgs_py.errors import FlexlinkError

__all__ = ["SHAPERS", "Shaper", "ShaperError", "design", "residual_vibration"]

FloatArray = NDArray[np.float64]

#: the shaper kinds and the number of impulses each puts per mode
SHAPERS = {"zv": 2, "zvd": 3, "zvdd": 4}


class ShaperError(FlexlinkError):
    """A shaper cannot be designed from these modes (the message says why)."""


@dataclass(frozen=True)
class Shaper:
    """Impulses ``amplitudes`` ``(M,)`` at ``times`` ``(M,)`` [s], ascending from 0."""

    amplitudes: FloatArray
    times: FloatArray

    @property
    def duration(self) -> float:
        """How much longer a shaped move takes [s]: the last impulse's time."""
        return float(self.times[-1])

    def then(self, other: Shaper) -> Shaper:
        """The convolution of two shapers (both modes cancelled)."""
        a = np.multiply.outer(self.amplitudes, other.amplitudes).ravel()
        t = np.add.outer(self.times, other.times).ravel()
        order = np.argsort(t, kind="stable")
        return Shaper(a[order], t[order])

    def shape(self, reference: Callable[[float], Reference], t: float) -> Reference:
        """Σ A_i r(t − t_i) of the reference function ``r`` at ``t`` [s]."""
        a = self.amplitudes
        parts = [reference(t - ti) for ti in self.times]
        theta = a @ np.array([p.theta for p in parts])
        rate = a @ np.array([p.theta_dot for p in parts])
        acceleration = a @ np.array([p.theta_ddot for p in parts])
        return Reference.of_finite(theta, rate, acceleration)


def _one_mode(kind: str, frequency_hz: float, damping_ratio: float) -> Shaper:
    if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
        raise ShaperError(f"a mode's frequency must be > 0 Hz, got {frequency_hz}")
    if not (math.isfinite(damping_ratio) and 0.0 <= damping_ratio < 1.0):
        raise ShaperError(f"a mode's damping ratio must be in [0, 1), got {damping_ratio}")
    omega = 2 * math.pi * frequency_hz
    root = math.sqrt(1.0 - damping_ratio**2)
    K = math.exp(-damping_ratio * math.pi / root)
    half = math.pi / (omega * root)
    count = SHAPERS[kind]
    binomial = [math.comb(count - 1, i) for i in range(count)]
    a = np.array([b * K**i for i, b in enumerate(binomial)])
    return Shaper(a / a.sum(), half * np.arange(count, dtype=float))


def design(kind: str, modes: Sequence[tuple[float, float]]) -> Shaper:
    """The ``kind`` shaper (one of :data:`SHAPERS`) for the modes (frequency [Hz],
    damping ratio), convolved over the modes.

    Raises:
        ShaperError: an unknown kind, no mode, or a frequency or damping out of range.
    """
    if kind not in SHAPERS:
        raise ShaperError(f"shaper must be one of {', '.join(SHAPERS)}, got {kind!r}")
    if not modes:
        raise ShaperError("a shaper needs at least one mode")
    shaper = Shaper(np.ones(1), np.zeros(1))
    for f, zeta in modes:
        shaper = shaper.then(_one_mode(kind, float(f), float(zeta)))
    return shaper


def residual_vibration(shaper: Shaper, frequency_hz: float, damping_ratio: float) -> float:
    """The residual vibration of a mode (frequency, ζ) after the shaper's impulses, as a
    fraction of an unshaped step's: e^{−ζω t_N} |Σ A_i e^{ζω t_i} e^{i ω_d t_i}|."""
    omega = 2 * math.pi * frequency_hz
    wd = omega * math.sqrt(1.0 - damping_ratio**2)
    t = shaper.times
    phasor = np.sum(shaper.amplitudes * np.exp(damping_ratio * omega * t) * np.exp(1j * wd * t))
    return float(math.exp(-damping_ratio * omega * t[-1]) * abs(phasor))
