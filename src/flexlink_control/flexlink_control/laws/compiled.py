"""Compiled arithmetic of the control laws (numba): one arm's sliding-mode (5.71) and
inverse-dynamics (5.9)–(5.10) torques from the model terms.

The numpy forms (:func:`flexlink_control.laws.sliding_mode.sliding_mode_torque`,
:func:`flexlink_control.laws.inverse_dynamics.inverse_dynamics_torque`) stay the reference;
their controllers call these for one arm (q of shape ``(N,)``) once the model's kernels
are attached (:meth:`flexlink_sim.model.dynamics.ArmModel.compile`, which every node does), and
``tests/flexlink_control/laws/test_compiled.py`` holds them equal (≤ 1e-12 relative). A law step
is a dozen small numpy calls in the reference; in a node process, where three processes
share two cores and nothing stays in cache between steps, each costs far more than in a
loop (the sliding-mode law alone added ~140 µs to the loop's median latency).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.linalg import LinAlgError

from flexlink_sim.compiled.dynamics import lu_solve
from flexlink_sim.compiled.jit import KernelCompileError, njit

__all__ = ["BOUNDARY_CODES", "inverse_dynamics_torque", "sliding_mode_torque", "warm_up_law"]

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
    return lu_solve(g, v.reshape(n, 1))[:, 0].copy(), s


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
    # rhs = [M21, elastic], elastic = h2 + D22 q̇2 + K22 q2; sol = M22⁻¹ rhs
    rhs = np.empty((m, n + 1))
    for i in range(m):
        for j in range(n):
            rhs[i, j] = M[n + i, j]
        damping = 0.0
        stiffness = 0.0
        for j in range(m):
            damping += D[n + i, n + j] * qd[n + j]
            stiffness += K[n + i, n + j] * q[n + j]
        rhs[i, n] = (h[n + i] + damping) + stiffness  # the reference's order of sums
    M22 = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            M22[i, j] = M[n + i, n + j]
    sol = lu_solve(M22, rhs)  # M22 of the book's published M need not be definite: LU
    u0 = np.empty(n)
    for i in range(n):
        u0[i] = theta_d_ddot[i] - kd[i] * (qd[i] - theta_d_dot[i]) - kp[i] * (q[i] - theta_d[i])
    tau = np.empty(n)
    schur = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            coupling = 0.0
            for k in range(m):
                coupling += M[i, n + k] * sol[k, j]
            schur[i, j] = M[i, j] - coupling
    for i in range(n):  # τ = (M11 − M12 M22⁻¹ M21) u0 + h1 − M12 M22⁻¹ elastic
        pd = 0.0
        for j in range(n):
            pd += schur[i, j] * u0[j]
        elastic = 0.0
        for k in range(m):
            elastic += M[i, n + k] * sol[k, n]
        tau[i] = (pd + h[i]) - elastic
    return tau


def warm_up_law(torque: Callable[..., Any], model: Any, gains: Any) -> None:
    """Compile (or load) a law's kernel when the law is built, not on a control step: one
    call of ``torque(model, q, q̇, θ_d, θ̇_d, θ̈_d, gains)`` at rest, if the model's kernels
    are attached (else the law runs its numpy form and there is nothing to compile).

    Raises:
        KernelCompileError: numba could not compile the kernel.
    """
    if model.compiled is None:
        return
    n, N = model.n_links, model.n_coordinates
    zero = np.zeros(n)
    try:
        torque(model, np.zeros(N), np.zeros(N), zero, zero, zero, gains)
    except LinAlgError:
        pass  # the kernel ran; the model is singular at rest (reported on a step)
    except Exception as exc:  # numba's errors have no common base a caller could name
        raise KernelCompileError(str(exc)) from exc
