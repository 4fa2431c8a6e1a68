"""Fixed-step integration of ``ẋ = f(t, x, *args)`` (the signature solve_ivp uses)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["integrate_rk4", "rk4_step"]

FloatArray = NDArray[np.float64]
Derivative = Callable[..., FloatArray]


def rk4_step(f: Derivative, t: float, x: FloatArray, dt: float, *args: Any) -> FloatArray:
    """One classical Runge–Kutta step of size ``dt`` [s]; returns x(t + dt)."""
    k1 = f(t, x, *args)
    k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1, *args)
    k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2, *args)
    k4 = f(t + dt, x + dt * k3, *args)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_rk4(
    f: Derivative, x0: FloatArray, t0: float, dt: float, n_steps: int, *args: Any
) -> tuple[FloatArray, FloatArray]:
    """``n_steps`` RK4 steps from (t0, x0).

    Returns:
        t: times, shape ``(n_steps + 1,)`` [s]; x: states, shape ``(n_steps + 1, len(x0))``.
    """
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and > 0, got {dt}")
    if n_steps < 0:
        raise ValueError(f"n_steps must be >= 0, got {n_steps}")
    xs = np.empty((n_steps + 1, np.asarray(x0).shape[0]))
    xs[0] = x0
    x = np.asarray(x0, dtype=float)
    for k in range(n_steps):
        x = rk4_step(f, t0 + k * dt, x, dt, *args)
        xs[k + 1] = x
    times = np.asarray(t0 + dt * np.arange(n_steps + 1), dtype=float)
    return times, xs
