"""Compiled kernels of the arm's dynamics (numba): M(q), h(q, q̇), q̈ and the RK4 step.

The numpy forms (:mod:`flexlink_sim.model.expansion`, :meth:`ArmModel.accelerations`,
:func:`flexlink_sim.model.integrators.rk4_step` over :func:`flexlink_sim.model.dynamics.dynamics`) stay the
reference; ``tests/flexlink_sim/compiled/test_dynamics.py`` holds these equal to them (≤ 1e-12
relative) on every preset. The arithmetic is the expansion's, term for term, written as
loops over the few coordinates of one arm: one evaluation of deluca's M and h is ~1 µs
instead of ~35 µs of small-array numpy calls.

Kernels are compiled with ``cache=True`` (the machine code is kept in ``__pycache__``) and
warmed up when a :class:`CompiledDynamics` is built or asked for more
(:meth:`CompiledDynamics.warm_up`), that is when a node starts, never on a control step;
each node warms only the kernels it uses (the simulator the RK4 step, the estimator M and
h, the controllers M, h and the joint dynamics), and the model uses a compiled kernel
only once it is warm. A contact surface is not compiled: with one, the simulator
steps the numpy form.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.compiled.jit import KernelCompileError, njit
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import ArmModel, AssumedModesModel, ConstantInertiaModel
from flexlink_sim.model.expansion import InertiaExpansion

__all__ = [
    "KERNELS",
    "CompiledDynamics",
    "KernelCompileError",
    "attach",
    "cholesky",
    "compiled_for",
    "lu_solve",
    "pack_contact",
]

FloatArray = NDArray[np.float64]

#: the kernels of :class:`CompiledDynamics` by name
KERNELS = ("rk4", "mass_matrix_and_bias", "joint_dynamics", "tip")


@njit
def _mass_bias(q: Any, qd: Any, E: Any, M: Any, h: Any) -> Any:
    """M (N, N) and h (N,) of the expansion E (see ``_pack``), written into M and h."""
    (n, tensor, g_idx, a_idx, b_idx, pair_rates, iu, ju, gravity, W, angle_map) = E
    N = q.shape[0]
    P = pair_rates.shape[0]
    R = tensor.shape[0]
    K = tensor.shape[1]
    U = 1 + N - n
    G = 1 + 2 * P
    cos = np.empty(P)
    sin = np.empty(P)
    t = np.empty(G)
    t_dot = np.empty(G)
    t[0] = 1.0
    t_dot[0] = 0.0
    for p in range(P):
        delta = 0.0
        rate = 0.0
        for k in range(N):
            delta += pair_rates[p, k] * q[k]
            rate += pair_rates[p, k] * qd[k]
        c = np.cos(delta)
        s = np.sin(delta)
        cos[p] = c
        sin[p] = s
        t[1 + 2 * p] = c
        t[2 + 2 * p] = s
        t_dot[1 + 2 * p] = -s * rate
        t_dot[2 + 2 * p] = c * rate
    u = np.empty(U)
    u_dot = np.empty(U)
    u[0] = 1.0
    u_dot[0] = 0.0
    for a in range(1, U):
        u[a] = q[n + a - 1]
        u_dot[a] = qd[n + a - 1]
    # s_r = q̇ᵀ T_r q̇ over the upper triangle (off-diagonal entries twice)
    qq = np.empty(K)
    for k in range(K):
        i, j = iu[k], ju[k]
        qq[k] = qd[i] * qd[j] * (1.0 if i == j else 2.0)
    Mu = np.zeros(K)
    Mdu = np.zeros(K)
    weight = np.zeros(P)
    grad = np.zeros(N)
    for r in range(R):
        g, a, b = g_idx[r], a_idx[r], b_idx[r]
        tg, ua, ub = t[g], u[a], u[b]
        uu = ua * ub
        c_r = tg * uu
        cd_r = t_dot[g] * uu + tg * (u_dot[a] * ub + ua * u_dot[b])
        s_r = 0.0
        for k in range(K):
            x = tensor[r, k]
            Mu[k] += x * c_r
            Mdu[k] += x * cd_r
            s_r += x * qq[k]
        if g > 0:
            p = (g - 1) // 2
            if g % 2 == 1:  # a cos term: ∂cos/∂Δ = −sin
                weight[p] -= sin[p] * s_r * uu
            else:
                weight[p] += cos[p] * s_r * uu
        st = s_r * tg
        if a > 0:
            grad[n + a - 1] += st * ub
        if b > 0:
            grad[n + b - 1] += st * ua
    for p in range(P):
        for k in range(N):
            grad[k] += pair_rates[p, k] * weight[p]
    for k in range(K):
        i, j = iu[k], ju[k]
        M[i, j] = Mu[k]
        M[j, i] = Mu[k]
    for i in range(N):
        acc = 0.0
        for k in range(K):
            if iu[k] == i:
                acc += Mdu[k] * qd[ju[k]]
            elif ju[k] == i:
                acc += Mdu[k] * qd[iu[k]]
        h[i] = acc - 0.5 * grad[i]
    if gravity != 0.0:
        for j in range(n):
            alpha = 0.0
            for k in range(N):
                alpha += angle_map[j, k] * q[k]
            sa = np.sin(alpha)
            ca = np.cos(alpha)
            for a in range(U):
                for k in range(N):
                    h[k] += gravity * u[a] * (sa * W[j, 0, a, k] + ca * W[j, 1, a, k])


@njit
def cholesky(A: Any) -> Any:
    """(L, ok) with A = L Lᵀ; ok False if A is not positive definite (the filter's
    kernels use it too)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return L, False
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L, True


@njit
def lu_solve(A: Any, B: Any) -> Any:
    """X with A X = B, B ``(n, m)`` (A square, LU with partial pivoting); NaN if A is
    singular. numpy's ``linalg.solve`` compiles slowly in numba; the filter's and the laws'
    kernels use this."""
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
def _cholesky_solve(M: Any, rhs: Any, out: Any) -> Any:
    """out = M⁻¹ rhs for symmetric positive-definite M; False if M is not."""
    N = M.shape[0]
    L, ok = cholesky(M)
    if not ok:
        return False
    for i in range(N):
        s = rhs[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(N - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, N):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
    return True


@njit
def _mass_and_forces(q: Any, qd: Any, tau: Any, E: Any, C: Any) -> Any:
    """M(q) and the right-hand side of (5.42), B τ − h − D q̇ − K q (τ may be empty)."""
    N = q.shape[0]
    _, D, K_ = C
    M = np.empty((N, N))
    h = np.empty(N)
    _mass_bias(q, qd, E, M, h)
    rhs = np.empty(N)
    for i in range(N):
        acc = -h[i]
        if i < tau.shape[0]:
            acc += tau[i]
        for j in range(N):
            acc -= D[i, j] * qd[j] + K_[i, j] * q[j]
        rhs[i] = acc
    return M, rhs


@njit
def _tip(q: Any, T: Any) -> Any:
    """Tip position p ``(2,)`` [m] and Jacobian J = ∂p/∂q ``(2, N)`` of the last link: the
    tip points of :meth:`Kinematics.evaluate` (5.33–5.41), link by link. ``T`` is
    (angle map ``(n + 1, N)``, lengths ``(n,)``, tip mode values ``(n, m_max)``, first mode
    column ``(n,)``, modes ``(n,)``)."""
    A, lengths, tip_phi, v_start, v_count = T
    n = lengths.shape[0]
    N = q.shape[0]
    p = np.zeros(2)
    J = np.zeros((2, N))
    for i in range(n):
        alpha = 0.0
        for k in range(N):
            alpha += A[i, k] * q[k]
        c = np.cos(alpha)
        s = np.sin(alpha)
        y0 = lengths[i]
        y1 = 0.0
        for j in range(v_count[i]):
            y1 += tip_phi[i, j] * q[v_start[i] + j]
        p0 = p[0] + (c * y0 - s * y1)
        p1 = p[1] + (s * y0 + c * y1)
        p[0] = p0
        p[1] = p1
        sy0 = -s * y0 - c * y1  # S R y, the derivative of R y by α
        sy1 = c * y0 - s * y1
        for k in range(N):
            J[0, k] += sy0 * A[i, k]
            J[1, k] += sy1 * A[i, k]
        for j in range(v_count[i]):
            J[0, v_start[i] + j] += -s * tip_phi[i, j]
            J[1, v_start[i] + j] += c * tip_phi[i, j]
    return p, J


@njit
def _contact_force(p: Any, p_dot0: float, p_dot1: float, surface: Any) -> Any:
    """(F_x, F_y) of the tip on the surface (5.47 with damping, one-sided; ContactSurface.force);
    surface = (point ``(2,)``, inward unit normal ``(2,)``, K_e, B_e)."""
    point, eta, stiffness, damping = surface
    delta = eta[0] * (p[0] - point[0]) + eta[1] * (p[1] - point[1])
    if delta <= 0.0:
        return 0.0, 0.0
    f_n = max(stiffness * delta + damping * (eta[0] * p_dot0 + eta[1] * p_dot1), 0.0)
    return f_n * eta[0], f_n * eta[1]


@njit
def _derivative(
    x: Any, tau: Any, kind: Any, E: Any, C: Any, T: Any, surface: Any, contact: Any, out: Any
) -> Any:
    """ẋ = [q̇, q̈] into out; False if M(q) is not positive definite. ``kind`` 0: the
    assumed-modes expansion E; 1: the constant model C = (M⁻¹, M⁻¹D, M⁻¹K). With
    ``contact`` the tip's reaction −Jᵀ F_c enters the generalised forces (5.42)."""
    N = x.shape[0] // 2
    n = tau.shape[0]
    for k in range(N):
        out[k] = x[N + k]
    Q = np.zeros(N)
    for j in range(n):
        Q[j] = tau[j]
    if contact:
        p, J = _tip(x[:N], T)
        v0 = 0.0
        v1 = 0.0
        for k in range(N):
            v0 += J[0, k] * x[N + k]
            v1 += J[1, k] * x[N + k]
        f0, f1 = _contact_force(p, v0, v1, surface)
        for k in range(N):
            Q[k] -= J[0, k] * f0 + J[1, k] * f1
    if kind == 1:
        Minv, MinvD, MinvK = C
        for i in range(N):
            acc = 0.0
            for j in range(N):
                acc += Minv[i, j] * Q[j]
            for j in range(N):
                acc -= MinvD[i, j] * x[N + j] + MinvK[i, j] * x[j]
            out[N + i] = acc
        return True
    M, rhs = _mass_and_forces(x[:N], x[N:], Q, E, C)
    qdd = np.empty(N)
    ok = _cholesky_solve(M, rhs, qdd)
    for k in range(N):
        out[N + k] = qdd[k]
    return ok


@njit
def _rk4(
    x: Any,
    tau: Any,
    noise: Any,
    dist: Any,
    t0: Any,
    h: Any,
    substeps: Any,
    kind: Any,
    E: Any,
    C: Any,
    T: Any,
    surface: Any,
    contact: Any,
) -> Any:
    """``substeps`` RK4 steps of size h from (t0, x) with the applied torque
    τ + c + a cos(ω t + φ) + noise (dist = [c, a, ω, φ], each (n,)); returns
    (x(t0 + substeps·h), ok). One call site of the derivative (the stages loop): the
    kernel compiles in a fraction of the time four inlined copies take."""
    S = x.shape[0]
    n = tau.shape[0]
    applied = np.empty(n)
    k = np.empty((4, S))
    y = np.empty(S)
    xs = x.copy()
    ok = True
    for step in range(substeps):
        t = t0 + step * h
        for stage in range(4):
            ts = t if stage == 0 else (t + h if stage == 3 else t + 0.5 * h)
            for j in range(n):
                applied[j] = (
                    tau[j] + dist[0, j] + dist[1, j] * np.cos(dist[2, j] * ts + dist[3, j]) + noise[j]
                )
            if stage == 0:
                for i in range(S):
                    y[i] = xs[i]
            else:
                c = h if stage == 3 else 0.5 * h
                for i in range(S):
                    y[i] = xs[i] + c * k[stage - 1, i]
            ok &= _derivative(y, applied, kind, E, C, T, surface, contact, k[stage])
        for i in range(S):
            xs[i] = xs[i] + (h / 6.0) * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    return xs, ok


@njit
def _joint_dynamics(q: Any, qd: Any, E: Any, C: Any, n: int) -> Any:
    """f ``(n,)`` and g ``(n, n)`` of θ̈ = f + g τ (see :func:`flexlink_sim.model.dynamics.joint_dynamics`):
    g is the joint block of M⁻¹, f the joint rows of M⁻¹(−h − D q̇ − K q); None if M(q)
    is not positive definite."""
    N = q.shape[0]
    M, rhs = _mass_and_forces(q, qd, np.zeros(0), E, C)
    y = np.empty(N)
    ok = _cholesky_solve(M, rhs, y)
    g = np.empty((n, n))
    e = np.zeros(N)
    col = np.empty(N)
    for j in range(n):  # M symmetric: column j of M⁻¹ is its row j
        e[:] = 0.0
        e[j] = 1.0
        ok &= _cholesky_solve(M, e, col)
        for i in range(n):
            g[i, j] = col[i]
    return y[:n].copy(), g, ok


@njit
def _tip_out(q: Any, T: Any) -> Any:
    return _tip(q, T)


@njit
def _mass_bias_out(q: Any, qd: Any, E: Any) -> Any:
    N = q.shape[0]
    M = np.empty((N, N))
    h = np.empty(N)
    _mass_bias(q, qd, E, M, h)
    return M, h


def _pack_tip(model: ArmModel) -> tuple[Any, ...]:
    """The kinematics of the tip points in :func:`_tip`'s layout."""
    kin = model.kinematics
    n = kin.n_links
    width = max(1, max(kin.modes_per_link))
    tip_phi = np.zeros((n, width))
    for i, phi in enumerate(kin.tip_phi):
        tip_phi[i, : phi.shape[0]] = phi
    return (
        np.ascontiguousarray(kin.angle_map, dtype=np.float64),
        np.asarray(kin.lengths, dtype=np.float64),
        tip_phi,
        np.array([vs.start for vs in kin.v_slices], dtype=np.int64),
        np.array(kin.modes_per_link, dtype=np.int64),
    )


def pack_contact(contact: ContactSurface | None) -> tuple[Any, ...]:
    """A contact surface in the kernels' layout (a placeholder without one)."""
    if contact is None:
        return (np.zeros(2), np.array([0.0, 1.0]), 1.0, 0.0)
    return (
        np.asarray(contact.point, dtype=np.float64),
        np.asarray(contact.unit_normal, dtype=np.float64),
        float(contact.stiffness),
        float(contact.damping),
    )


_NO_CONTACT = pack_contact(None)


def _pack(expansion: InertiaExpansion) -> tuple[Any, ...]:
    """The expansion's arrays in the kernels' layout."""
    e = expansion
    iu, ju = e._upper
    return (
        int(e.n_links),
        np.ascontiguousarray(e.tensor, dtype=np.float64),
        np.ascontiguousarray(e._g, dtype=np.int64),
        np.ascontiguousarray(e._a, dtype=np.int64),
        np.ascontiguousarray(e._b, dtype=np.int64),
        np.ascontiguousarray(e._pair_rates, dtype=np.float64).reshape(len(e.pairs), e.n_coordinates),
        np.ascontiguousarray(iu, dtype=np.int64),
        np.ascontiguousarray(ju, dtype=np.int64),
        float(e.gravity),
        np.ascontiguousarray(e._gravity_tensor, dtype=np.float64),
        np.ascontiguousarray(e._angle_map, dtype=np.float64),
    )


class CompiledDynamics:
    """The compiled dynamics of one arm, with or without a contact surface. Building it compiles (or loads
    from the cache) and runs the kernels named in ``kernels`` (of :data:`KERNELS`) once.

    Raises:
        KernelCompileError: numba could not compile a kernel (the message says what to do).
        ValueError: a kernel name is not one of :data:`KERNELS`.
    """

    def __init__(self, model: ArmModel, kernels: tuple[str, ...] = KERNELS):
        self.model = model
        self.ready: set[str] = set()
        N = model.n_coordinates
        if isinstance(model, ConstantInertiaModel):
            self.kind = 1
            inverse = model._inverse
            self._C = (
                np.ascontiguousarray(inverse),
                np.ascontiguousarray(model._inverse_damping),
                np.ascontiguousarray(model._inverse_stiffness),
            )
            # the expansion is unused for the constant model: a valid empty one
            self._E = _pack_empty(model.n_links, N)
        elif isinstance(model, AssumedModesModel):
            self.kind = 0
            self._E = _pack(model.expansion)
            self._C = (
                np.zeros((N, N)),
                np.ascontiguousarray(model.damping),
                np.ascontiguousarray(model.stiffness),
            )
        else:
            raise TypeError(f"no compiled form for {type(model).__name__}")
        self._T = _pack_tip(model)
        self.warm_up(*kernels)

    def warm_up(self, *kernels: str) -> None:
        """Compile (or load) and run once the named kernels not yet warm. The constant
        model has no compiled M, h or joint dynamics (they are constants)."""
        unknown = set(kernels) - set(KERNELS)
        if unknown:
            raise ValueError(f"no compiled kernel {sorted(unknown)}; there are {', '.join(KERNELS)}")
        for name in kernels:
            if name in self.ready or (self.kind != 0 and name in ("mass_matrix_and_bias", "joint_dynamics")):
                continue
            try:
                self._run_once(name)
            except Exception as exc:  # numba's errors have no common base a caller could name
                raise KernelCompileError(str(exc)) from exc
            self.ready.add(name)

    def _run_once(self, kernel: str) -> None:
        n, N = self.model.n_links, self.model.n_coordinates
        if kernel == "rk4":
            self.rk4(np.zeros(2 * N), np.zeros(n), np.zeros(n), np.zeros((4, n)), 0.0, 1e-3, 1, _NO_CONTACT)
        elif kernel == "tip":
            self.tip(np.zeros(N))
        elif kernel == "mass_matrix_and_bias":
            self.mass_matrix_and_bias(np.zeros(N), np.zeros(N))
        else:
            self.joint_dynamics(np.zeros(N), np.zeros(N))

    def has(self, kernel: str) -> bool:
        """Whether ``kernel`` is warm (compiled and run once)."""
        return kernel in self.ready

    def mass_matrix_and_bias(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """M(q) ``(N, N)`` and h = F + G ``(N,)`` (assumed-modes models only)."""
        if self.kind != 0:
            return self.model.mass_matrix_and_bias(q, qd)
        M, h = _mass_bias_out(
            np.ascontiguousarray(q, dtype=np.float64), np.ascontiguousarray(qd, dtype=np.float64), self._E
        )
        return M, h

    def joint_dynamics(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """f ``(n,)`` and g ``(n, n)`` of θ̈ = f + g τ at (q, q̇) (assumed-modes models;
        the constant model's are :func:`flexlink_sim.model.dynamics.joint_dynamics`).

        Raises:
            numpy.linalg.LinAlgError: M(q) is not positive definite.
        """
        if self.kind != 0:
            raise TypeError("joint_dynamics is compiled for assumed-modes models only")
        f, g, ok = _joint_dynamics(
            np.ascontiguousarray(q, dtype=np.float64),
            np.ascontiguousarray(qd, dtype=np.float64),
            self._E,
            self._C,
            self.model.n_links,
        )
        if not ok:
            raise np.linalg.LinAlgError("M(q) is not positive definite")
        return f, g

    def tip(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Tip position p ``(2,)`` [m] and J = ∂p/∂q ``(2, N)``: :meth:`Kinematics.tip`."""
        p, J = _tip_out(np.ascontiguousarray(q, dtype=np.float64), self._T)
        return p, J

    def rk4(
        self,
        x: FloatArray,
        tau: FloatArray,
        noise: FloatArray,
        disturbance: FloatArray,
        t0: float,
        h: float,
        substeps: int,
        contact: tuple[Any, ...] | None = None,
    ) -> tuple[FloatArray, bool]:
        """``substeps`` RK4 steps of size ``h`` [s] from (t0, x ``(2N,)``) under τ ``(n,)``
        plus the disturbance rows [c, a, ω, φ] ``(4, n)`` and the held ``noise`` ``(n,)``,
        against the surface ``contact`` (:func:`pack_contact`; None: free motion).
        Returns x and False if M(q) was not positive definite at some stage."""
        out, ok = _rk4(
            np.ascontiguousarray(x, dtype=np.float64),
            np.ascontiguousarray(tau, dtype=np.float64),
            np.ascontiguousarray(noise, dtype=np.float64),
            np.ascontiguousarray(disturbance, dtype=np.float64),
            float(t0),
            float(h),
            int(substeps),
            self.kind,
            self._E,
            self._C,
            self._T,
            _NO_CONTACT if contact is None else contact,
            contact is not None,
        )
        return out, bool(ok)


def attach(model: ArmModel, *kernels: str) -> CompiledDynamics:
    """Build (or load from the cache) and attach the model's compiled kernels, warming the
    named ones (of :data:`KERNELS`; default all); returns them. Nodes do it at start-up for
    the kernels they use; the numpy forms stay the reference, and are used for any kernel
    not warmed (:meth:`ArmModel.kernel`)."""
    if model.compiled is None:
        model.compiled = CompiledDynamics(model, ())
    compiled: CompiledDynamics = model.compiled
    compiled.warm_up(*(kernels or KERNELS))
    return compiled


def compiled_for(model: ArmModel, *kernels: str) -> CompiledDynamics:
    """The model's attached kernels (:func:`attach`) with ``kernels`` warmed, or new ones
    of its arm with only those."""
    if model.compiled is not None:
        compiled: CompiledDynamics = model.compiled
        compiled.warm_up(*kernels)
        return compiled
    return CompiledDynamics(model, kernels)


def _pack_empty(n: int, N: int) -> tuple[Any, ...]:
    return (
        n,
        np.zeros((0, 0)),
        np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=np.int64),
        np.zeros((0, N)),
        np.zeros(0, dtype=np.int64),
        np.zeros(0, dtype=np.int64),
        0.0,
        np.zeros((0, 2, 0, 0)),
        np.zeros((0, 0)),
    )
