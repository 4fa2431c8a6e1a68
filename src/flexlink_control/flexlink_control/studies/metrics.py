"""Performance metrics of a recorded run: pure numpy on sampled signals.

Every function takes times ``t`` [s] of shape ``(k,)`` (increasing) and signals of shape
``(k,)`` or ``(k, m)`` (one column per joint or mode) and returns one value per column.
Integrals use the trapezoidal rule on the recorded samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "SETTLING_BAND",
    "control_energy",
    "iae",
    "overshoot_percent",
    "relative_rms_error",
    "rms",
    "settling_time",
    "window",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: the settling band, as a fraction of the step size
SETTLING_BAND = 0.02


def _columns(y: FloatArray) -> FloatArray:
    y = np.asarray(y, dtype=float)
    return y[:, None] if y.ndim == 1 else y


def window(t: FloatArray, seconds: float) -> BoolArray:
    """Mask of the last ``seconds`` of ``t`` (all of it if the run is shorter)."""
    t = np.asarray(t, dtype=float)
    return np.asarray(t >= t[-1] - seconds)


def rms(y: FloatArray) -> FloatArray:
    """Root mean square of each column, ``(m,)``."""
    y = _columns(y)
    return np.asarray(np.sqrt(np.mean(y**2, axis=0)))


def iae(t: FloatArray, e: FloatArray) -> FloatArray:
    """Integral of the absolute error ∫|e| dt of each column, ``(m,)`` [unit·s]."""
    return np.asarray(np.trapezoid(np.abs(_columns(e)), np.asarray(t, dtype=float), axis=0))


def control_energy(t: FloatArray, tau: FloatArray) -> FloatArray:
    """∫τ² dt of each joint, ``(n,)`` [N²·m²·s] (the quadratic control cost)."""
    return np.asarray(np.trapezoid(_columns(tau) ** 2, np.asarray(t, dtype=float), axis=0))


def settling_time(
    t: FloatArray, y: FloatArray, target: FloatArray, start: FloatArray, band: float = SETTLING_BAND
) -> list[float | None]:
    """Time after which each column stays within ``band``·|target − start| of its target.

    ``None`` for a column that is outside the band at the last sample (not settled), or
    whose step is zero (no step to settle). The time is that of the first sample of the
    final stay inside the band, measured on ``t``'s own axis.
    """
    t = np.asarray(t, dtype=float)
    y = _columns(y)
    target = np.broadcast_to(np.asarray(target, dtype=float), (y.shape[1],))
    start = np.broadcast_to(np.asarray(start, dtype=float), (y.shape[1],))
    out: list[float | None] = []
    for j in range(y.shape[1]):
        step = abs(target[j] - start[j])
        if step == 0.0:
            out.append(None)
            continue
        outside = np.flatnonzero(np.abs(y[:, j] - target[j]) > band * step)
        if outside.size == 0:
            out.append(float(t[0]))
        elif outside[-1] == t.size - 1:
            out.append(None)
        else:
            out.append(float(t[outside[-1] + 1]))
    return out


def overshoot_percent(y: FloatArray, target: FloatArray, start: FloatArray) -> list[float | None]:
    """Largest excursion beyond the target, in the direction of the step, in % of the step.

    0 when the response never passes its target; ``None`` when the step is zero."""
    y = _columns(y)
    target = np.broadcast_to(np.asarray(target, dtype=float), (y.shape[1],))
    start = np.broadcast_to(np.asarray(start, dtype=float), (y.shape[1],))
    out: list[float | None] = []
    for j in range(y.shape[1]):
        step = target[j] - start[j]
        if step == 0.0:
            out.append(None)
            continue
        beyond = float(np.max((y[:, j] - target[j]) * np.sign(step)))
        out.append(100.0 * max(beyond, 0.0) / abs(step))
    return out


def relative_rms_error(estimate: FloatArray, truth: FloatArray) -> float:
    """‖estimate − truth‖_rms / ‖truth‖_rms over all samples and columns together."""
    estimate, truth = _columns(estimate), _columns(truth)
    scale = float(np.sqrt(np.mean(truth**2)))
    err = float(np.sqrt(np.mean((estimate - truth) ** 2)))
    return err / scale if scale > 0.0 else float("inf") if err > 0.0 else 0.0
