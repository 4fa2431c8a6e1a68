"""Compiled kernels of the Kalman filter (numba): the predict and update of
:class:`~flexlink_estimation.kalman.filter.ArmKalmanFilter`, with deluca's re-linearisation and
its Tustin solve.

The reference is the numpy form in :mod:`flexlink_estimation.kalman.filter` (filterpy's
``predict``/``update`` with the model from :func:`~flexlink_estimation.kalman.filter.continuous_model`
and :func:`~flexlink_estimation.kalman.filter.tustin`); ``tests/flexlink_estimation/kalman/test_compiled.py``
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

from flexlink_sim.compiled.dynamics import cholesky as _cholesky
from flexlink_sim.compiled.dynamics import lu_solve as _lu_solve
from flexlink_sim.compiled.jit import njit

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
def _all_finite(a: Any) -> bool:
    """Whether every entry of the 1-D a is finite (2-D arrays are passed raveled: one
    compilation, not two)."""
    for v in a:  # noqa: SIM110 (a loop numba compiles without a generator)
        if not np.isfinite(v):
            return False
    return True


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
    Pp = _matmul_t(_matmul(F, P), F)
    for i in range(n):
        for j in range(n):
            Pp[i, j] += Q[i, j]
    ok = _all_finite(xp) and _all_finite(Pp.ravel())
    return xp, Pp, OK if ok else NOT_FINITE


@njit
def relinearised(M: Any, K: Any, D: Any, B_in: Any, n_dist: int, dt: float) -> Any:
    """F, B of one Tustin step of (5.81) at the inertia M ``(N, N)``, with ``n_dist``
    random-walk disturbance torques entering through ``B_in`` ``(N, n)``: the numpy form's
    :func:`continuous_model` and :func:`tustin`. NaN if M is not positive definite.

    With A = [[0, I], [−M⁻¹K, −M⁻¹D]] (and the disturbance column M⁻¹B_in), the Tustin
    system (I − A dt/2) [F, B] = [I + A dt/2, dt B_u] is assembled entry by entry (the
    same roundings as the numpy form's array expressions, which compile slowly)."""
    N = M.shape[0]
    S = 2 * N
    dim = S + n_dist
    L, ok = _cholesky(M)
    if not ok:
        F = np.empty((dim, dim))
        Bd = np.empty((dim, N))
        F[:, :] = np.nan
        Bd[:, :] = np.nan
        return F, Bd
    Minv = _cholesky_solve(L, np.eye(N))
    MK = _matmul(Minv, K)
    MD = _matmul(Minv, D)
    half = 0.5 * dt
    lhs = np.zeros((dim, dim))
    rhs = np.zeros((dim, dim + N))
    for i in range(dim):
        lhs[i, i] = 1.0
        rhs[i, i] = 1.0
    for i in range(N):  # A[i, N + i] = 1
        lhs[i, N + i] -= half
        rhs[i, N + i] += half
    for i in range(N):
        for j in range(N):
            a = half * -MK[i, j]
            lhs[N + i, j] -= a
            rhs[N + i, j] += a
            a = half * -MD[i, j]
            lhs[N + i, N + j] -= a
            rhs[N + i, N + j] += a
            rhs[N + i, dim + j] = dt * Minv[i, j]
        for j in range(n_dist):  # d enters as a joint torque: A[:S, S:] = B_u B_in
            acc = 0.0
            for k in range(N):
                acc += Minv[i, k] * B_in[k, j]
            a = half * acc
            lhs[N + i, S + j] -= a
            rhs[N + i, S + j] += a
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
    S = _matmul(H, PHT)
    for i in range(m):
        for j in range(m):
            S[i, j] += R[i, j]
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
    I_KH = _matmul(K, H)
    for i in range(n):
        for j in range(n):
            I_KH[i, j] = (1.0 if i == j else 0.0) - I_KH[i, j]
    Pn = _matmul_t(_matmul(I_KH, P), I_KH)
    KRK = _matmul_t(_matmul(K, R), K)
    for i in range(n):
        for j in range(n):
            Pn[i, j] += KRK[i, j]
    if not _all_finite(xn):
        return xn, Pn, y, S, nis, NOT_FINITE
    sym = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            sym[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    _, ok = _cholesky(sym)
    return xn, sym, y, S, nis, OK if ok else NOT_POSITIVE_DEFINITE
