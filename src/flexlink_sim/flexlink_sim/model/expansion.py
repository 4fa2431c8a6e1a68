"""M(q), F(q, q̇) and G(q) of the assumed-modes arm as constant tensors times a few
functions of q, precomputed once: the fast form of the point-mass sums of model.py.

The point-mass sums (see :class:`flexlink_sim.model.dynamics.AssumedModesModel`) define

    M = Σ_p m_p J_pᵀ J_p + M_rot,     h = F + G = Σ_p m_p J_pᵀ (J̇_p q̇ + [0, g]).

A point at abscissa x on link i has ``J_p = Σ_{j ∈ chain(p)} R(α_j) Λ_j(x_j)``: the
chain is every link j < i at its tip (x_j = L_j) and link i at x. The frame-local
factor ``Λ_j(x) = [[−(φ_j(x)·v_j) A_j], [x A_j + φ_j(x)ᵀ E_j]]`` (2 × N; A_j is row j of
the angle map, E_j selects v_j) is affine in the monomials ``u = [1, v]``:
``Λ_j = Σ_a u_a Λ_j^a``. With ``R(α_j)ᵀ R(α_k) = cos Δ_jk I + sin Δ_jk S``,
``Δ_jk = α_k − α_j`` (linear in q),

    M(q) = Σ_g Σ_ab  t_g(q) u_a u_b  T_gab,
        t = [1, cos Δ_jk, sin Δ_jk for each pair j < k],

with constant N × N tensors T_gab summed over the points once. Each term of M is then
a product of known functions ``c_r(q) = t_g u_a u_b``, so M = c(q) · T is one matrix
product, and Lagrange's Coriolis/centrifugal vector follows without J̇:

    F = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q,   Ṁ = ċ · T,   ∂(q̇ᵀ M q̇)/∂q = Σ_r (q̇ᵀ T_r q̇) ∂c_r/∂q.

Gravity is linear in u per frame: ``G = g Σ_j Σ_a u_a (sin α_j W_j0^a + cos α_j W_j1^a)``.
Nothing is approximated: the tensors are the same sums as the point-mass form (tests
check both agree to rounding). Arrays put the coordinates first and an optional batch
axis last (q of shape ``(N,)`` or ``(N, B)``, as ``solve_ivp(..., vectorized=True)``
passes them), so B arms are evaluated by the same few array operations as one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.model.kinematics import Kinematics, PointSet

__all__ = ["InertiaExpansion", "cholesky_solve"]

FloatArray = NDArray[np.float64]


# a frame-local factor Λ: its affine part (U, 2, N) and its quadratic part (U, U, 2, N) or None
Local = tuple[FloatArray, FloatArray | None]


def _squeeze(local: Local) -> Local:
    """The one point of a factor evaluated at a single abscissa."""
    L, Q = local
    return L[0], None if Q is None else Q[0]


def _scaled(local: Local, mass: float) -> Local:
    L, Q = local
    return mass * L, None if Q is None else mass * Q


def _product(left: Local, rotation: FloatArray, right: Local) -> FloatArray:
    """Λᵀ R Λ′ as coefficients of u_a u_b, shape (U, U, N, N), to second order in v: the
    affine parts' product and each quadratic part against the other's constant part
    (the dropped products are O(v³))."""
    L, Q = left
    Lr, Qr = right
    out = np.einsum("axn,xy,byk->abnk", L, rotation, Lr)
    if Qr is not None:
        out += np.einsum("xn,xy,abyk->abnk", L[0], rotation, Qr)
    if Q is not None:
        out += np.einsum("abxn,xy,yk->abnk", Q, rotation, Lr[0])
    return np.asarray(out, dtype=float)


class InertiaExpansion:
    """Precomputed tensors of M, F, G for point masses ``weights`` at ``points``.

    Shapes: q, q̇ ``(N,)`` or ``(N, B)``; M ``(N, N[, B])``; h ``(N[, B])``.

    Args:
        kinematics: the arm's kinematics (angle map, mode slices).
        points: the material points of each link, tip last.
        weights: per link, the mass of each point [kg], shape ``(P_i,)``.
        rotary_inertia: the constant rotary-inertia part of M, shape ``(N, N)``.
        gravity: g [m/s²] along −y of the base frame.
    """

    def __init__(
        self,
        kinematics: Kinematics,
        points: PointSet,
        weights: Sequence[FloatArray],
        rotary_inertia: FloatArray,
        gravity: float,
        foreshortening: Sequence[FloatArray] | None = None,
    ):
        kin = kinematics
        n, N = kin.n_links, kin.n_coordinates
        self.n_links, self.n_coordinates = n, N
        self.n_monomials = U = 1 + N - n
        self.pairs = [(j, k) for j in range(n) for k in range(j + 1, n)]
        self.n_groups = G = 1 + 2 * len(self.pairs)
        self.gravity = float(gravity)
        self.foreshortening = foreshortening is not None
        if self.foreshortening and self.gravity != 0.0:
            raise ValueError("the foreshortening terms are not implemented with gravity")
        A = kin.angle_map[:n]

        # Λ_j(x) for points x of link j: the affine part Σ_a u_a Λ^a, shape (P, U, 2, N),
        # and with foreshortening the quadratic part Σ_ab u_a u_b Λ^ab, (P, U, U, 2, N)
        def local(j: int, x: FloatArray, phi: FloatArray, gram: FloatArray | None) -> Local:
            vs = kin.v_slices[j]
            L = np.zeros((x.shape[0], U, 2, N))
            L[:, 0, 1, :] = x[:, None] * A[j]
            L[:, 0, 1, vs] += phi
            first = 1 + vs.start - n
            for k in range(phi.shape[1]):
                L[:, first + k, 0, :] = -phi[:, k, None] * A[j]
            if gram is None:
                return L, None
            # y = [x − ½ vᵀ S(x) v, φ·v]: ∂y₀/∂v = −(S v)ᵀ in row 0 (affine in u), and
            # row 1's x A_j becomes (x − ½ vᵀ S v) A_j (quadratic in u)
            Q = np.zeros((x.shape[0], U, U, 2, N))
            m = phi.shape[1]
            for k in range(m):
                L[:, first + k, 0, vs] -= gram[:, :, k]
                for r in range(m):
                    Q[:, first + k, first + r, 1, :] = -0.5 * gram[:, k, r, None] * A[j]
            return L, Q

        grams: list[FloatArray | None] = list(foreshortening) if foreshortening is not None else [None] * n
        tips = []
        for j, gram in enumerate(grams):
            tip_gram = None if gram is None else gram[-1:]  # the tip is each link's last point
            tips.append(_squeeze(local(j, np.array([kin.lengths[j]]), kin.tip_phi[j][None, :], tip_gram)))
        S = np.array([[0.0, -1.0], [1.0, 0.0]])
        I2 = np.eye(2)
        T = np.zeros((G, U, U, N, N))
        W = np.zeros((n, 2, U, N))
        for i in range(n):
            Li, Qi = local(i, points.x[i], points.phi[i], grams[i])  # (P, U, 2, N)
            m = np.asarray(weights[i], dtype=float)
            point_sum = (
                np.einsum("p,paxn->axn", m, Li),
                None if Qi is None else np.einsum("p,pabxn->abxn", m, Qi),
            )
            chain_sum = [_scaled(tips[j], m.sum()) for j in range(i)] + [point_sum]
            # same-frame terms (cos 0 = 1, the sin term vanishes): Σ_p m_p Λ_jᵀ Λ_j
            T[0] += np.einsum("p,paxn,pbxk->abnk", m, Li, Li)
            if Qi is not None:
                mixed = np.einsum("p,pxn,pabxk->abnk", m, Li[:, 0], Qi)
                T[0] += mixed + mixed.transpose(0, 1, 3, 2)
            for j in range(i):
                T[0] += m.sum() * _product(tips[j], I2, tips[j])
            # Σ_p m_p Λ_jᵀ R(Δ_jk) Λ_k + its transpose (the (k, j) term), j < k ≤ i: Λ_j is
            # link j's tip for every point, Λ_k a tip (k < i) or the point itself (k = i)
            for j in range(i):
                for k in range(j + 1, i + 1):
                    g = 1 + 2 * self.pairs.index((j, k))
                    cross_c = _product(tips[j], I2, chain_sum[k])
                    cross_s = _product(tips[j], S, chain_sum[k])
                    T[g] += cross_c + cross_c.transpose(1, 0, 3, 2)
                    T[g + 1] += cross_s + cross_s.transpose(1, 0, 3, 2)
            # gravity: row 1 of R_j Λ_j = sin α_j Λ_j[0] + cos α_j Λ_j[1], summed over points
            for j in range(i + 1):
                W[j] += chain_sum[j][0].transpose(1, 0, 2)
        T[0, 0, 0] += rotary_inertia
        self._compile(T, W, A)

    def _compile(self, T: FloatArray, W: FloatArray, A: FloatArray) -> None:
        """Keep only the products t_g u_a u_b (a ≤ b) whose coefficient is not zero, with
        the upper triangle of each (symmetric) coefficient: deluca's 75 × 36 tensor has
        16 × 21 entries that matter."""
        n, N, G, U = self.n_links, self.n_coordinates, self.n_groups, self.n_monomials
        iu = np.triu_indices(N)
        self._upper = iu
        full = np.zeros((N, N), dtype=int)
        full[iu] = np.arange(iu[0].size)
        full[iu[1], iu[0]] = np.arange(iu[0].size)
        self._full_index = full.ravel()
        rows, coefficients = [], []
        scale = float(np.abs(T).max())
        for g in range(G):
            for a in range(U):
                for b in range(a, U):
                    X = T[g, a, b] + (T[g, b, a] if b != a else 0.0)
                    X = 0.5 * (X + X.T)
                    if np.abs(X).max() > 1e-14 * scale:
                        rows.append((g, a, b))
                        coefficients.append(X[iu])
        index = np.array(rows, dtype=int).reshape(-1, 3)
        self._g, self._a, self._b = index[:, 0], index[:, 1], index[:, 2]
        self.tensor = np.array(coefficients).reshape(len(rows), iu[0].size)  # (R, K)
        self._tensor_t = np.ascontiguousarray(self.tensor.T)  # (K, R)
        R = len(rows)
        # for ½ ∂(q̇ᵀ M q̇)/∂q: which products hold a pair's cos / sin, and which v they hold
        pairs = len(self.pairs)
        cos_of = np.zeros((pairs, R))
        sin_of = np.zeros((pairs, R))
        for r, g in enumerate(self._g):
            if g > 0:
                (cos_of if g % 2 == 1 else sin_of)[(g - 1) // 2, r] = 1.0
        self._cos_of, self._sin_of = cos_of, sin_of
        dA = np.array([A[k] - A[j] for j, k in self.pairs]).reshape(pairs, N)
        self._pair_rates = dA  # ∂Δ_jk/∂q, shape (pairs, N)
        self._pair_rates_t = np.ascontiguousarray(dA.T)
        lift_a, lift_b = np.zeros((N, R)), np.zeros((N, R))  # ∂(u_a u_b)/∂v = u_b e_a + u_a e_b
        for r, (a, b) in enumerate(zip(self._a, self._b, strict=True)):
            if a > 0:
                lift_a[n + a - 1, r] = 1.0
            if b > 0:
                lift_b[n + b - 1, r] = 1.0
        self._lift_a, self._lift_b = lift_a, lift_b
        self._pair_weight = 2.0 - np.eye(N)[iu]  # q̇_i q̇_j counted twice off the diagonal
        self._gravity_tensor = W  # (n, 2 [sin, cos], U, N)
        self._angle_map = A

    # -- the functions c(q); arrays have the coordinates first, batch axes last ---------------
    def _trig(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """t(q) (G, …), the pair angles' cos and sin (pairs, …)."""
        delta = self._pair_rates @ q
        c, s = np.cos(delta), np.sin(delta)
        t = np.empty((self.n_groups, *q.shape[1:]))
        t[0] = 1.0
        t[1::2] = c
        t[2::2] = s
        return t, c, s

    def _monomials(self, q: FloatArray) -> FloatArray:
        u = np.empty((self.n_monomials, *q.shape[1:]))
        u[0] = 1.0
        u[1:] = q[self.n_links :]
        return u

    def _matrix(self, upper: FloatArray) -> FloatArray:
        N = self.n_coordinates
        return upper[self._full_index].reshape(N, N, *upper.shape[1:])

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M(q), shape ``(N, N[, B])`` for q ``(N[, B])``."""
        t, _, _ = self._trig(q)
        u = self._monomials(q)
        c = t[self._g] * u[self._a] * u[self._b]
        return self._matrix(self._tensor_t @ c)

    def mass_matrix_and_bias(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """M(q) ``(N, N[, B])`` and h = F(q, q̇) + G(q) ``(N[, B])``."""
        t, cos, sin = self._trig(q)
        rate = self._pair_rates @ qd  # Δ̇_jk
        t_dot = np.zeros_like(t)
        t_dot[1::2] = -sin * rate
        t_dot[2::2] = cos * rate
        u = self._monomials(q)
        u_dot = self._monomials(qd)
        u_dot[0] = 0.0
        tg, ua, ub = t[self._g], u[self._a], u[self._b]
        uu = ua * ub
        c = tg * uu
        c_dot = t_dot[self._g] * uu + tg * (u_dot[self._a] * ub + ua * u_dot[self._b])
        M = self._matrix(self._tensor_t @ c)
        M_dot = self._matrix(self._tensor_t @ c_dot)
        # s_r = q̇ᵀ T_r q̇, then ½ Σ_r s_r ∂c_r/∂q (through t_g and through u_a u_b)
        i, j = self._upper
        qq = (qd[i] * qd[j]) * self._pair_weight.reshape(-1, *([1] * (qd.ndim - 1)))
        s = self.tensor @ qq
        su = s * uu
        weight = cos * (self._sin_of @ su) - sin * (self._cos_of @ su)
        st = s * tg
        grad = self._pair_rates_t @ weight + self._lift_a @ (st * ub) + self._lift_b @ (st * ua)
        h = np.einsum("ij...,j...->i...", M_dot, qd) - 0.5 * grad
        if self.gravity != 0.0:
            h = h + self.gravity_vector(q)
        return M, h

    def gravity_vector(self, q: FloatArray) -> FloatArray:
        """G(q) = ∂V_g/∂q, shape ``(N[, B])``."""
        if self.gravity == 0.0:
            return np.zeros(q.shape)
        alpha = self._angle_map @ q  # (n, …)
        sc = np.stack([np.sin(alpha), np.cos(alpha)], axis=1)  # (n, 2, …)
        u = self._monomials(q)
        G = np.einsum("jr...,a...,jran->n...", sc, u, self._gravity_tensor)
        return np.asarray(self.gravity * G, dtype=float)


def cholesky_solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """x with A x = b for symmetric positive-definite A.

    Shapes: A ``(N, N)`` with b ``(N[, k])``; or a batch, A ``(N, N, B)`` with b
    ``(N, B)`` or ``(N, k, B)`` (k right-hand sides per arm).

    A without a batch axis goes to LAPACK. With a batch axis the Cholesky factorisation
    runs column by column over all arms at once: numpy's batched ``solve`` loops over the
    arms in C and took ~0.46 µs per 6 × 6 system here, this ~0.19 µs at B = 10 000.

    Raises:
        numpy.linalg.LinAlgError: A is not positive definite (for some arm).
    """
    if A.ndim == 2:
        return np.asarray(np.linalg.solve(A, b), dtype=float)
    n = A.shape[0]
    vector = b.ndim == 2
    L = np.zeros_like(A)
    for j in range(n):
        d = A[j, j] - np.square(L[j, :j]).sum(axis=0)
        if not np.all(d > 0.0):
            raise np.linalg.LinAlgError("matrix is not positive definite")
        L[j, j] = np.sqrt(d)
        if j + 1 < n:
            L[j + 1 :, j] = (A[j + 1 :, j] - (L[j + 1 :, :j] * L[j, :j][None]).sum(axis=1)) / L[j, j]
    # forward and back substitution; a vector b keeps its 2-D layout (faster than (N, 1, B))
    Lr = L if vector else L[:, :, None, :]
    y = np.empty(b.shape)
    for i in range(n):
        y[i] = (b[i] - (Lr[i, :i] * y[:i]).sum(axis=0)) / L[i, i]
    x = np.empty(b.shape)
    for i in reversed(range(n)):
        x[i] = (y[i] - (Lr[i + 1 :, i] * x[i + 1 :]).sum(axis=0)) / L[i, i]
    return x
