"""Compiled kernels of the Kalman filter (numba): the predict and update of
:class:`~flexlink_estimation.filter.ArmKalmanFilter`, with deluca's re-linearisation and
its Tustin solve.

The reference is the numpy form in :mod:`flexlink_estimation.filter` (filterpy's
``predict``/``update`` with the model from :func:`~flexlink_estimation.filter.continuous_model`
and :func:`~flexlink_estimation.filter.tustin`); ``tests/flexlink_estimation/test_kernels.py``
holds these equal to it. The arithmetic is the same: x⁻ = F x + B u, P⁻ = F P Fᵀ + Q;
y = z − H x, S = H P Hᵀ + R, K = P Hᵀ S⁻¹, x⁺ = x + K y,
P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ (Joseph form), re-symmetrised. The solves are written
out (Cholesky for the symmetric S and M, LU with partial pivoting for Tustin's
I − A dt/2) rather than numpy's ``linalg``, which numba compiles slowly: the estimator
started in 16 s on an empty cache with those, 3.4 s with these.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlink_sim.jit import njit
from flexlink_sim.kernels import cholesky as _cholesky

__all__ = ["GATED", "NOT_FINITE", "NOT_POSITIVE_DEFINITE", "OK", "predict", "relinearised", "update"]

OK, GATED, NOT_FINITE, NOT_POSITIVE_DEFINITE = 0, 1, 2, 3


@njit
def _matmul(A: Any, B: Any) -> Any:
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[p, j]
    return C


@njit
def _matmul_t(A: Any, B: Any) -> Any:
    """A Bᵀ."""
    n, k = A.shape
    m = B.shape[0]
    C = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            s = 0.0
            for p in range(k):
                s += A[i, p] * B[j, p]
            C[i, j] = s
    return C


@njit
def _cholesky_solve(L: Any, B: Any) -> Any:
    """X with L Lᵀ X = B, B ``(n, m)``."""
    n, m = B.shape
    X = B.copy()
    for c in range(m):
        for i in range(n):
            s = X[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(n - 1, -1, -1):
            s = X[i, c]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X


@njit
def _lu_solve(A: Any, B: Any) -> Any:
    """X with A X = B (A square, LU with partial pivoting); NaN if A is singular."""
    n = A.shape[0]
    m = B.shape[1]
    LU = A.copy()
    X = B.copy()
    for k in range(n):
        p = k
        big = abs(LU[k, k])
        for i in range(k + 1, n):
            if abs(LU[i, k]) > big:
                big = abs(LU[i, k])
                p = i
        if big == 0.0:
            X[:, :] = np.nan
            return X
        if p != k:
            for j in range(n):
                LU[k, j], LU[p, j] = LU[p, j], LU[k, j]
            for j in range(m):
                X[k, j], X[p, j] = X[p, j], X[k, j]
        for i in range(k + 1, n):
            f = LU[i, k] / LU[k, k]
            LU[i, k] = f
            for j in range(k + 1, n):
                LU[i, j] -= f * LU[k, j]
            for j in range(m):
                X[i, j] -= f * X[k, j]
    for c in range(m):
        for i in range(n - 1, -1, -1):
            s = X[i, c]
            for j in range(i + 1, n):
                s -= LU[i, j] * X[j, c]
            X[i, c] = s / LU[i, i]
    return X


@njit
def predict(x: Any, P: Any, F: Any, B: Any, u: Any, Q: Any) -> Any:
    """(x⁻, P⁻, status) of one time update."""
    n = x.shape[0]
    xp = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += F[i, j] * x[j]
        for j in range(u.shape[0]):
            s += B[i, j] * u[j]
        xp[i] = s
    Pp = _matmul_t(_matmul(F, P), F) + Q
    ok = np.all(np.isfinite(xp)) and np.all(np.isfinite(Pp))
    return xp, Pp, OK if ok else NOT_FINITE


@njit
def relinearised(M: Any, K: Any, D: Any, B_in: Any, n_dist: int, dt: float) -> Any:
    """F, B of one Tustin step of (5.81) at the inertia M ``(N, N)``, with ``n_dist``
    random-walk disturbance torques entering through ``B_in`` ``(N, n)``: the numpy form's
    :func:`continuous_model` and :func:`tustin`. NaN if M is not positive definite."""
    N = M.shape[0]
    L, ok = _cholesky(M)
    if not ok:
        return np.full((2 * N + n_dist, 2 * N + n_dist), np.nan), np.full((2 * N + n_dist, N), np.nan)
    Minv = _cholesky_solve(L, np.eye(N))
    MK = _matmul(Minv, K)
    MD = _matmul(Minv, D)
    S = 2 * N
    dim = S + n_dist
    A = np.zeros((dim, dim))
    Bu = np.zeros((dim, N))
    for i in range(N):
        A[i, N + i] = 1.0
        for j in range(N):
            A[N + i, j] = -MK[i, j]
            A[N + i, N + j] = -MD[i, j]
            Bu[N + i, j] = Minv[i, j]
    if n_dist:
        A[:S, S:] = _matmul(np.ascontiguousarray(Bu[:S]), B_in)
    lhs = np.eye(dim) - 0.5 * dt * A
    rhs = np.empty((dim, dim + N))
    rhs[:, :dim] = np.eye(dim) + 0.5 * dt * A
    rhs[:, dim:] = dt * Bu
    solved = _lu_solve(lhs, rhs)
    return np.ascontiguousarray(solved[:, :dim]), np.ascontiguousarray(solved[:, dim:])


@njit
def update(x: Any, P: Any, z: Any, H: Any, R: Any, gate: float) -> Any:
    """(x⁺, P⁺, y, S, NIS, status); status GATED leaves x and P as they were."""
    n = x.shape[0]
    m = z.shape[0]
    y = np.empty(m)
    for i in range(m):
        s = z[i]
        for j in range(n):
            s -= H[i, j] * x[j]
        y[i] = s
    PHT = _matmul_t(P, H)  # (n, m)
    S = _matmul(H, PHT) + R
    L, ok = _cholesky(S)
    if not ok:
        return x, P, y, S, np.nan, NOT_POSITIVE_DEFINITE
    w = _cholesky_solve(L, y.reshape(m, 1))
    nis = 0.0
    for i in range(m):
        nis += y[i] * w[i, 0]
    if gate > 0.0 and nis > gate:
        return x, P, y, S, nis, GATED
    K = np.ascontiguousarray(_cholesky_solve(L, np.ascontiguousarray(PHT.T)).T)  # P Hᵀ S⁻¹
    xn = x.copy()
    for i in range(n):
        for j in range(m):
            xn[i] += K[i, j] * y[j]
    I_KH = np.eye(n) - _matmul(K, H)
    Pn = _matmul_t(_matmul(I_KH, P), I_KH) + _matmul_t(_matmul(K, R), K)
    if not np.all(np.isfinite(xn)):
        return xn, Pn, y, S, nis, NOT_FINITE
    Pn = 0.5 * (Pn + Pn.T)
    _, ok = _cholesky(Pn)
    return xn, Pn, y, S, nis, OK if ok else NOT_POSITIVE_DEFINITE
