"""Compiled kernel of the batched population (numba): one RK4 step of B arms at once.

The numpy form, :meth:`flexlink_sim.simulation.population.ArmPopulation.dynamics` under
:func:`flexlink_sim.model.integrators.rk4_step`, stays the reference;
``tests/flexlink_sim/compiled/test_batch.py`` holds this equal to it (≤ 1e-12 relative)
on every preset, with and without stiffness, damping and payload variations and the
sine disturbance, for several batch shapes.

The arithmetic is the expansion's (:mod:`flexlink_sim.compiled.dynamics`, term for term), with two
changes of layout that make it fast over many arms:

* arrays keep the arms on the last axis, as the population does (``(N, B)``,
  ``(N, N, B)``), and every innermost loop runs over the arms, so it is contiguous and
  the compiler vectorises it;
* the expansion's tensor is read as a sparse matrix (row r: the entries of the upper
  triangle it adds to); deluca's has 115 non-zeros of 336.

The whole step, four stages with the payload's expansion and the batched Cholesky
solve, is one call without temporaries in Python; :func:`population_rollout` runs many
steps under a recorded torque in one call, with a linear output map (an identification's
simulated measurements).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.compiled.dynamics import _pack, _pack_empty
from flexlink_sim.compiled.jit import njit
from flexlink_sim.model.expansion import InertiaExpansion

__all__ = ["pack_sparse", "population_rk4", "population_rollout"]

FloatArray = NDArray[np.float64]


def pack_sparse(expansion: InertiaExpansion | None, n: int, N: int) -> tuple[Any, ...]:
    """(E, S): the kernels' layout of the expansion (empty if None) and its tensor in CSR
    form (row start ``(R + 1,)``, column ``(nnz,)``, value ``(nnz,)``)."""
    if expansion is None:
        return _pack_empty(n, N), (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
    E = _pack(expansion)
    tensor = E[1]
    rows, cols = np.nonzero(tensor)
    start = np.searchsorted(rows, np.arange(tensor.shape[0] + 1)).astype(np.int64)
    return E, (start, cols.astype(np.int64), np.ascontiguousarray(tensor[rows, cols]))


@njit(error_model="numpy")
def _add_mass_bias(q: Any, qd: Any, E: Any, S: Any, scale: Any, M: Any, h: Any) -> None:
    """M ``(N, N, B)`` += scale·M_E(q) (its lower triangle) and h ``(N, B)`` +=
    scale·h_E(q, q̇), scale ``(B,)``."""
    (n, tensor, g_idx, a_idx, b_idx, pair_rates, iu, ju, gravity, W, angle_map) = E
    row_start, nz_k, nz_val = S
    N, B = q.shape
    P = pair_rates.shape[0]
    R = tensor.shape[0]
    K = tensor.shape[1]
    U = 1 + N - n
    G = 1 + 2 * P
    cos = np.empty((P, B))
    sin = np.empty((P, B))
    t = np.empty((G, B))
    t_dot = np.empty((G, B))
    t[0] = 1.0
    t_dot[0] = 0.0
    delta = np.empty(B)
    rate = np.empty(B)
    for p in range(P):
        delta[:] = 0.0
        rate[:] = 0.0
        for k in range(N):
            c = pair_rates[p, k]
            if c != 0.0:
                for b in range(B):
                    delta[b] += c * q[k, b]
                    rate[b] += c * qd[k, b]
        for b in range(B):
            cs = np.cos(delta[b])
            sn = np.sin(delta[b])
            cos[p, b] = cs
            sin[p, b] = sn
            t[1 + 2 * p, b] = cs
            t[2 + 2 * p, b] = sn
            t_dot[1 + 2 * p, b] = -sn * rate[b]
            t_dot[2 + 2 * p, b] = cs * rate[b]
    u = np.empty((U, B))
    u_dot = np.empty((U, B))
    u[0] = 1.0
    u_dot[0] = 0.0
    for a in range(1, U):
        for b in range(B):
            u[a, b] = q[n + a - 1, b]
            u_dot[a, b] = qd[n + a - 1, b]
    qq = np.empty((K, B))
    for k in range(K):
        i, j = iu[k], ju[k]
        two = 1.0 if i == j else 2.0
        for b in range(B):
            qq[k, b] = qd[i, b] * qd[j, b] * two
    Mu = np.zeros((K, B))
    Mdu = np.zeros((K, B))
    weight = np.zeros((P, B))
    grad = np.zeros((N, B))
    uu = np.empty(B)
    c_r = np.empty(B)
    cd_r = np.empty(B)
    s_r = np.empty(B)
    for r in range(R):
        g, a, bb = g_idx[r], a_idx[r], b_idx[r]
        for b in range(B):
            ua, ub, tg = u[a, b], u[bb, b], t[g, b]
            uu[b] = ua * ub
            c_r[b] = tg * uu[b]
            cd_r[b] = t_dot[g, b] * uu[b] + tg * (u_dot[a, b] * ub + ua * u_dot[bb, b])
            s_r[b] = 0.0
        for z in range(row_start[r], row_start[r + 1]):
            k = nz_k[z]
            x = nz_val[z]
            for b in range(B):
                Mu[k, b] += x * c_r[b]
                Mdu[k, b] += x * cd_r[b]
                s_r[b] += x * qq[k, b]
        if g > 0:
            p = (g - 1) // 2
            if g % 2 == 1:  # a cos term: ∂cos/∂Δ = −sin
                for b in range(B):
                    weight[p, b] -= sin[p, b] * s_r[b] * uu[b]
            else:
                for b in range(B):
                    weight[p, b] += cos[p, b] * s_r[b] * uu[b]
        if a > 0:
            for b in range(B):
                grad[n + a - 1, b] += s_r[b] * t[g, b] * u[bb, b]
        if bb > 0:
            for b in range(B):
                grad[n + bb - 1, b] += s_r[b] * t[g, b] * u[a, b]
    for p in range(P):
        for k in range(N):
            c = pair_rates[p, k]
            if c != 0.0:
                for b in range(B):
                    grad[k, b] += c * weight[p, b]
    for k in range(K):  # the lower triangle only: all the Cholesky solve reads
        i, j = iu[k], ju[k]
        for b in range(B):
            M[j, i, b] += scale[b] * Mu[k, b]
    acc = np.empty(B)
    for i in range(N):
        acc[:] = 0.0
        for k in range(K):
            if iu[k] == i:
                o = ju[k]
            elif ju[k] == i:
                o = iu[k]
            else:
                continue
            for b in range(B):
                acc[b] += Mdu[k, b] * qd[o, b]
        for b in range(B):
            h[i, b] += scale[b] * (acc[b] - 0.5 * grad[i, b])
    if gravity != 0.0:
        alpha = np.empty(B)
        for j in range(n):
            alpha[:] = 0.0
            for k in range(N):
                c = angle_map[j, k]
                if c != 0.0:
                    for b in range(B):
                        alpha[b] += c * q[k, b]
            for b in range(B):
                sa = np.sin(alpha[b])
                ca = np.cos(alpha[b])
                for a in range(U):
                    ga = gravity * u[a, b] * scale[b]
                    for k in range(N):
                        h[k, b] += ga * (sa * W[j, 0, a, k] + ca * W[j, 1, a, k])


@njit(error_model="numpy")
def _cholesky_solve_batch(M: Any, rhs: Any, out: Any) -> Any:
    """out ``(N, B)`` = M⁻¹ rhs per arm (M ``(N, N, B)`` symmetric positive definite, its
    lower triangle read); False if some arm's M is not. Divisions by the factor's
    diagonal are multiplications by its reciprocal (one rounding apart)."""
    N, _, B = M.shape
    L = np.zeros((N, N, B))
    inv = np.empty((N, B))
    d = np.empty(B)
    for j in range(N):
        d[:] = M[j, j]
        for k in range(j):
            for b in range(B):
                d[b] -= L[j, k, b] * L[j, k, b]
        for b in range(B):
            if not d[b] > 0.0:
                return False
        for b in range(B):
            r = np.sqrt(d[b])
            L[j, j, b] = r
            inv[j, b] = 1.0 / r
        for i in range(j + 1, N):
            for b in range(B):
                L[i, j, b] = M[i, j, b]
            for k in range(j):
                for b in range(B):
                    L[i, j, b] -= L[i, k, b] * L[j, k, b]
            for b in range(B):
                L[i, j, b] *= inv[j, b]
    for i in range(N):
        for b in range(B):
            out[i, b] = rhs[i, b]
        for k in range(i):
            for b in range(B):
                out[i, b] -= L[i, k, b] * out[k, b]
        for b in range(B):
            out[i, b] *= inv[i, b]
    for i in range(N - 1, -1, -1):
        for k in range(i + 1, N):
            for b in range(B):
                out[i, b] -= L[k, i, b] * out[k, b]
        for b in range(B):
            out[i, b] *= inv[i, b]
    return True


@njit(error_model="numpy")
def _derivative_batch(x: Any, tau: Any, model: Any, out: Any) -> Any:
    """ẋ ``(2N, B)`` of the arms at x under the applied torques τ ``(n, B)``, into out."""
    kind, E, S, E_unit, S_unit, payload, delta, k_rows, d_rows, B_in, D, K_, Minv, rotary, R = model
    N2, B = x.shape
    N = N2 // 2
    n = tau.shape[0]
    q = x[:N]
    qd = x[N:]
    out[:N] = qd
    rhs = np.zeros((N, B))
    for i in range(N):
        for j in range(n):
            c = B_in[i, j]
            if c != 0.0:
                for b in range(B):
                    rhs[i, b] += c * tau[j, b]
        for j in range(N):
            dc, kc = D[i, j], K_[i, j]
            if dc != 0.0:
                for b in range(B):
                    rhs[i, b] -= d_rows[i, b] * dc * qd[j, b]
            if kc != 0.0:
                for b in range(B):
                    rhs[i, b] -= k_rows[i, b] * kc * q[j, b]
    if kind == 1:  # the book's constant M
        for i in range(N):
            for b in range(B):
                out[N + i, b] = 0.0
            for j in range(N):
                c = Minv[i, j]
                for b in range(B):
                    out[N + i, b] += c * rhs[j, b]
        return True
    M = np.zeros((N, N, B))
    h = np.zeros((N, B))
    _add_mass_bias(q, qd, E, S, np.ones(B), M, h)
    if payload:
        _add_mass_bias(q, qd, E_unit, S_unit, delta, M, h)
    if rotary:  # the arms' own constant inertia (hub variations), its lower triangle
        for i in range(N):
            for j in range(i + 1):
                for b in range(B):
                    M[i, j, b] += R[i, j, b]
    for i in range(N):
        for b in range(B):
            rhs[i, b] -= h[i, b]
    return _cholesky_solve_batch(M, rhs, out[N:])


@njit(error_model="numpy")
def _population_rk4(
    x: Any, tau: Any, amplitude: Any, frequency: Any, phase: Any, t0: float, h: float, model: Any
) -> Any:
    """One RK4 step of size h [s] from (t0, x ``(2N, B)``) with τ ``(n, B)`` held and
    ``amplitude·cos(frequency·t + phase)`` ``(n, B)`` added; returns (x(t0 + h), ok)."""
    S2, B = x.shape
    n = tau.shape[0]
    applied = np.empty((n, B))
    k1 = np.empty((S2, B))
    k2 = np.empty((S2, B))
    k3 = np.empty((S2, B))
    k4 = np.empty((S2, B))
    y = np.empty((S2, B))
    ok = True
    for stage in range(4):
        ts = t0 if stage == 0 else (t0 + h if stage == 3 else t0 + 0.5 * h)
        for j in range(n):
            for b in range(B):
                applied[j, b] = tau[j, b] + amplitude[j, b] * np.cos(frequency[j, b] * ts + phase[j, b])
        if stage == 0:
            ok &= _derivative_batch(x, applied, model, k1)
        elif stage == 1:
            for i in range(S2):
                for b in range(B):
                    y[i, b] = x[i, b] + 0.5 * h * k1[i, b]
            ok &= _derivative_batch(y, applied, model, k2)
        elif stage == 2:
            for i in range(S2):
                for b in range(B):
                    y[i, b] = x[i, b] + 0.5 * h * k2[i, b]
            ok &= _derivative_batch(y, applied, model, k3)
        else:
            for i in range(S2):
                for b in range(B):
                    y[i, b] = x[i, b] + h * k3[i, b]
            ok &= _derivative_batch(y, applied, model, k4)
    for i in range(S2):
        for b in range(B):
            y[i, b] = x[i, b] + (h / 6.0) * (k1[i, b] + 2.0 * k2[i, b] + 2.0 * k3[i, b] + k4[i, b])
    return y, ok


def population_rk4(
    x: FloatArray,
    tau: FloatArray,
    disturbance: tuple[FloatArray, FloatArray, FloatArray],
    t0: float,
    h: float,
    model: tuple[Any, ...],
) -> tuple[FloatArray, bool]:
    """One RK4 step of the block of arms x ``(2N, b)`` under τ ``(n, b)`` held plus the
    sine disturbance (amplitude, frequency, phase, each ``(n, b)``); ``model`` is
    :meth:`ArmPopulation.kernel_model`'s tuple for the same arms. Returns
    (x(t0 + h), False if some arm's M(q) was not positive definite at some stage)."""
    amplitude, frequency, phase = disturbance
    out, ok = _population_rk4(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(tau, dtype=np.float64),
        np.ascontiguousarray(amplitude, dtype=np.float64),
        np.ascontiguousarray(frequency, dtype=np.float64),
        np.ascontiguousarray(phase, dtype=np.float64),
        float(t0),
        float(h),
        model,
    )
    return out, bool(ok)


@njit(error_model="numpy")
def _population_rollout(x0: Any, tau: Any, dt: Any, C: Any, model: Any, out: Any) -> Any:
    """Steps k = 0 … T−1 of size dt[k] from x0 ``(2N, B)`` under τ[k] ``(n,)`` (every arm
    the same torque), out[k] = C x_k ``(T + 1, O, B)``; returns the steps done (T, or the
    step at which some arm's M(q) was not positive definite)."""
    S2, B = x0.shape
    T, n = tau.shape
    n_out = C.shape[0]
    zeros = np.zeros((n, B))
    applied = np.empty((n, B))
    x = x0.copy()
    for o in range(n_out):
        for b in range(B):
            acc = 0.0
            for s in range(S2):
                acc += C[o, s] * x[s, b]
            out[0, o, b] = acc
    for k in range(T):
        for j in range(n):
            for b in range(B):
                applied[j, b] = tau[k, j]
        x, ok = _population_rk4(x, applied, zeros, zeros, zeros, 0.0, dt[k], model)
        if not ok:
            return k
        for o in range(n_out):
            for b in range(B):
                acc = 0.0
                for s in range(S2):
                    c = C[o, s]
                    if c != 0.0:
                        acc += c * x[s, b]
                out[k + 1, o, b] = acc
    return T


def population_rollout(
    x0: FloatArray, tau: FloatArray, dt: FloatArray, C: FloatArray, model: tuple[Any, ...]
) -> tuple[FloatArray, int]:
    """T RK4 steps of the block of arms from x0 ``(2N, b)``: step k of size dt[k] [s]
    ``(T,)`` with the torque τ[k] ``(T, n)`` held, the same for every arm, no
    disturbance. Returns (the outputs C x_k for k = 0 … T, ``(T + 1, O, b)``, with C
    ``(O, 2N)``; the steps done: T, or the step at which some arm's M(q) was not
    positive definite, the outputs after it left unset)."""
    T = tau.shape[0]
    out = np.empty((T + 1, C.shape[0], x0.shape[1]))
    done = _population_rollout(
        np.ascontiguousarray(x0, dtype=np.float64),
        np.ascontiguousarray(tau, dtype=np.float64),
        np.ascontiguousarray(dt, dtype=np.float64),
        np.ascontiguousarray(C, dtype=np.float64),
        model,
        out,
    )
    return out, int(done)
