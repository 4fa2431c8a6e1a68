"""Compiled arithmetic of the control laws (numba): one arm's sliding-mode (5.71) and
inverse-dynamics (5.9)–(5.10) torques from the model terms.

The numpy forms (:func:`flexlink_control.sliding_mode.sliding_mode_torque`,
:func:`flexlink_control.inverse_dynamics.inverse_dynamics_torque`) stay the reference;
their controllers call these for one arm (q of shape ``(N,)``) once the model's kernels
are attached (:meth:`flexlink_sim.model.ArmModel.compile`, which every node does), and
``tests/flexlink_control/test_kernels.py`` holds them equal (≤ 1e-12 relative). A law step
is a dozen small numpy calls in the reference; in a node process, where three processes
share two cores and nothing stays in cache between steps, each costs far more than in a
loop (the sliding-mode law alone added ~140 µs to the loop's median latency).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlink_sim.jit import njit

__all__ = ["BOUNDARY_CODES", "inverse_dynamics_torque", "sliding_mode_torque"]

#: the boundary-layer functions by code: sign, sat, tanh
BOUNDARY_CODES = {"sign": 0, "sat": 1, "tanh": 2}


@njit
def sliding_mode_torque(
    f: Any,
    g: Any,
    q: Any,
    qd: Any,
    theta_d: Any,
    theta_d_dot: Any,
    theta_d_ddot: Any,
    lam: Any,
    k: Any,
    boundary: int,
    phi: float,
) -> Any:
    """(τ, s) of (5.71): s = ė + λe, g τ = θ̈_d − f̂ − λ ė − k·switch(s)."""
    n = f.shape[0]
    s = np.empty(n)
    v = np.empty(n)
    for i in range(n):
        e = q[i] - theta_d[i]
        e_dot = qd[i] - theta_d_dot[i]
        s[i] = e_dot + lam[i] * e
        if boundary == 0:
            w = np.sign(s[i])
        elif boundary == 1:
            w = min(max(s[i] / phi, -1.0), 1.0)
        else:
            w = np.tanh(s[i] / phi)
        v[i] = theta_d_ddot[i] - f[i] - lam[i] * e_dot - k[i] * w
    return np.linalg.solve(g, v), s


@njit
def inverse_dynamics_torque(
    M: Any,
    h: Any,
    D: Any,
    K: Any,
    q: Any,
    qd: Any,
    theta_d: Any,
    theta_d_dot: Any,
    theta_d_ddot: Any,
    kp: Any,
    kd: Any,
) -> Any:
    """τ of (5.9)–(5.10): the Schur complement of M22 applied to the PD acceleration,
    plus the joint bias and the coupling of the elastic forces."""
    n = kp.shape[0]
    N = M.shape[0]
    m = N - n
    M11 = np.ascontiguousarray(M[:n, :n])
    M12 = np.ascontiguousarray(M[:n, n:])
    M22 = np.ascontiguousarray(M[n:, n:])
    qv = np.ascontiguousarray(q[n:])
    qdv = np.ascontiguousarray(qd[n:])
    elastic = h[n:] + np.ascontiguousarray(D[n:, n:]) @ qdv + np.ascontiguousarray(K[n:, n:]) @ qv
    rhs = np.empty((m, n + 1))
    rhs[:, :n] = M[n:, :n]
    rhs[:, n] = elastic
    sol = np.linalg.solve(M22, rhs)
    schur = M11 - M12 @ np.ascontiguousarray(sol[:, :n])
    u0 = np.empty(n)
    for i in range(n):
        u0[i] = theta_d_ddot[i] - kd[i] * (qd[i] - theta_d_dot[i]) - kp[i] * (q[i] - theta_d[i])
    return schur @ u0 + h[:n] - M12 @ np.ascontiguousarray(sol[:, n])
