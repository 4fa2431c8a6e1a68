"""Compiled kernels of the Kalman filter (numba): the predict and update of
:class:`~flexlink_estimation.filter.ArmKalmanFilter`, with deluca's re-linearisation and
its Tustin solve.

The reference is the numpy form in :mod:`flexlink_estimation.filter` (filterpy's
``predict``/``update`` with the model from :func:`~flexlink_estimation.filter.continuous_model`
and :func:`~flexlink_estimation.filter.tustin`); ``tests/flexlink_estimation/test_kernels.py``
holds these equal to it (≤ 1e-12 relative). The arithmetic is the same, in the same
order: x⁻ = F x + B u, P⁻ = F P Fᵀ + Q; y = z − H x, S = H P Hᵀ + R, K = P Hᵀ S⁻¹,
x⁺ = x + K y, P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ (Joseph form), re-symmetrised.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlink_sim.jit import njit

__all__ = ["GATED", "NOT_FINITE", "NOT_POSITIVE_DEFINITE", "OK", "predict", "relinearised", "update"]

OK, GATED, NOT_FINITE, NOT_POSITIVE_DEFINITE = 0, 1, 2, 3


@njit
def predict(x: Any, P: Any, F: Any, B: Any, u: Any, Q: Any) -> Any:
    """(x⁻, P⁻, status) of one time update."""
    xp = F @ x + B @ u
    Pp = (F @ P) @ F.T + Q
    ok = np.all(np.isfinite(xp)) and np.all(np.isfinite(Pp))
    return xp, Pp, OK if ok else NOT_FINITE


@njit
def relinearised(M: Any, K: Any, D: Any, B_in: Any, n_dist: int, dt: float) -> Any:
    """F, B of one Tustin step of (5.81) at the inertia M ``(N, N)``, with ``n_dist``
    random-walk disturbance torques entering through ``B_in`` ``(N, n)``: the numpy form's
    :func:`continuous_model` and :func:`tustin`."""
    N = M.shape[0]
    Minv = np.linalg.inv(M)
    S = 2 * N
    dim = S + n_dist
    A = np.zeros((dim, dim))
    Bu = np.zeros((dim, N))
    for i in range(N):
        A[i, N + i] = 1.0
    A[N:S, :N] = -(Minv @ K)
    A[N:S, N:S] = -(Minv @ D)
    Bu[N:S, :] = Minv
    if n_dist:
        A[:S, S:] = Bu[:S] @ B_in
    half = 0.5 * dt * A
    lhs = np.eye(dim) - half
    rhs = np.empty((dim, dim + N))
    rhs[:, :dim] = np.eye(dim) + half
    rhs[:, dim:] = dt * Bu
    solved = np.linalg.solve(lhs, rhs)
    return np.ascontiguousarray(solved[:, :dim]), np.ascontiguousarray(solved[:, dim:])


@njit
def update(x: Any, P: Any, z: Any, H: Any, R: Any, gate: float) -> Any:
    """(x⁺, P⁺, y, S, NIS, status); status GATED leaves x and P as they were."""
    y = z - H @ x
    PHT = P @ H.T
    S = H @ PHT + R
    nis = float(y @ np.linalg.solve(S, y))
    if gate > 0.0 and nis > gate:
        return x, P, y, S, nis, GATED
    K = PHT @ np.linalg.inv(S)
    xn = x + K @ y
    I_KH = np.eye(x.shape[0]) - K @ H
    Pn = (I_KH @ P) @ I_KH.T + (K @ R) @ K.T
    if not np.all(np.isfinite(xn)):
        return xn, Pn, y, S, nis, NOT_FINITE
    Pn = 0.5 * (Pn + Pn.T)
    # positive definite: a Cholesky factorisation exists (numba's raises, so by hand)
    n = Pn.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = Pn[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return xn, Pn, y, S, nis, NOT_POSITIVE_DEFINITE
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = Pn[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return xn, Pn, y, S, nis, OK
