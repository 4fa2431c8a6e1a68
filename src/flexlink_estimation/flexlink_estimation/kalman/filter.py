"""Kalman filter of the flexible arm's full state from joint and strain sensors (§5.3.3).

Continuous model (5.81) from the flexlink_sim model, never re-derived here:

    ẋ = A(q) x + B(q) u_a,   A = [[0, I], [−M⁻¹K, −M⁻¹D]],   B = [[0], [M⁻¹]],
    u_a = B_in τ − h(q, q̇)                      (generalised forces; h = F + G)

For the book's constant M (F = G = 0) this is (5.82) with its erratum corrected
(B = [0; N11; N21] acting on τ, docs/errata.md). For a configuration-dependent M(q)
(deluca, single) A and B are re-evaluated at the current estimate every step, with
the bias h(x̂) as a known input: the seed's u_a = T − F₁ − G₁, generalised ("frozen
inertia" linearisation; the sensitivity of M⁻¹ to q is neglected over one step).

Discretisation: ``zoh`` (:func:`zoh`, one matrix exponential, as
``scipy.signal.cont2discrete(..., method="zoh")`` computes it) or ``tustin`` (the seed's,
:func:`tustin`). For Tustin scipy's ``cont2discrete`` also returns C_d, D_d, which describe
the bilinear-transformed state (y = C_d x̃ + D_d u). We estimate the physical state, so the
measurement matrix stays C and (A_d, B_d) are used as the trapezoidal rule.
``scipy.signal`` is not imported: its import (scipy.stats, scipy.interpolate) was 0.9 s
of every estimator's and launcher's start-up.

Optional disturbance states: d ∈ Rⁿ, a random walk torque added to τ (the seed's runs
push the arm with an unmodelled 0.3 cos t), estimated with the state.

The recursion is filterpy's ``KalmanFilter`` (predict with the input, update with the
measurement; Joseph-form covariance update), kept for inspection as ``self.kf``
(``x_prior``, ``P_prior``, ``x_post``, ``P_post``, ``y``, ``S``); the compiled filter keeps
the same arrays under the same names in a :class:`FilterState` and does not import
filterpy (its import, which brings scipy.stats, was 0.6 s of the estimator's start-up). Every update computes
the innovation, its normalised square (NIS) and the covariance trace; the covariance is
re-symmetrised and checked positive definite.

By default the steps run compiled (:mod:`flexlink_estimation.kalman.compiled`, numba; built when
the filter is): the same arithmetic, ~10× faster; ``compiled=False`` runs filterpy, the
reference the tests hold the kernels to. The ``zoh`` re-linearisation (a matrix
exponential) stays in scipy either way.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from flexlink_estimation.kalman import compiled as kernels
from flexlink_estimation.kalman.config import (
    DISCRETISATIONS,
    MEASUREMENT_SETS,
    FilterConfig,
    FilterConfigError,
    FilterError,
)
from flexlink_sim.compiled.dynamics import compiled_for
from flexlink_sim.compiled.jit import KernelCompileError
from flexlink_sim.model.dynamics import ArmModel

__all__ = [
    "DISCRETISATIONS",
    "MEASUREMENT_SETS",
    "ArmKalmanFilter",
    "FilterConfig",
    "FilterConfigError",
    "FilterError",
    "FilterState",
    "continuous_model",
    "tustin",
    "zoh",
]

FloatArray = NDArray[np.float64]


def tustin(A: FloatArray, B: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """A_d = (I − A dt/2)⁻¹ (I + A dt/2), B_d = (I − A dt/2)⁻¹ B dt: the bilinear transform
    of ``scipy.signal.cont2discrete(..., method="bilinear")`` (its generalised bilinear
    rule with α = ½), in one solve; scipy's wrapper took 120 µs of a 290 µs filter step."""
    n = A.shape[0]
    half = 0.5 * dt * A
    solved = np.linalg.solve(np.eye(n) - half, np.hstack([np.eye(n) + half, dt * B]))
    return np.asarray(solved[:, :n], dtype=float), np.asarray(solved[:, n:], dtype=float)


def zoh(A: FloatArray, B: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """A_d = e^(A dt), B_d = ∫₀^dt e^(A s) ds B: the zero-order hold, read off the exponential
    of the block matrix [[A, B], [0, 0]] dt (what ``scipy.signal.cont2discrete`` does for
    ``method="zoh"``). A ``(n, n)``, B ``(n, m)``, dt [s]."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A * dt
    block[:n, n:] = B * dt
    phi = expm(block)
    return np.asarray(phi[:n, :n], dtype=float), np.asarray(phi[:n, n:], dtype=float)


def continuous_model(
    model: ArmModel, q: FloatArray, M: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """A (2N×2N) and B (2N×N, acting on generalised forces u_a) of (5.81) at q
    (``M``: M(q) when the caller has it already)."""
    N = model.n_coordinates
    Minv = np.linalg.inv(model.mass_matrix(q) if M is None else M)
    A = np.zeros((2 * N, 2 * N))
    A[:N, N:] = np.eye(N)
    A[N:, :N] = -Minv @ model.stiffness
    A[N:, N:] = -Minv @ model.damping
    B = np.zeros((2 * N, N))
    B[N:, :] = Minv
    return A, B


class FilterState:
    """The arrays filterpy's ``KalmanFilter`` keeps, under its names, for the compiled
    filter: x ``(dim_x,)``, P, the model H ``(dim_z, dim_x)`` and R, the last prior and
    posterior, the innovation y ``(dim_z,)`` and its covariance S."""

    def __init__(self, dim_x: int, dim_z: int):
        self.x = np.zeros(dim_x)
        self.P = np.eye(dim_x)
        self.H = np.zeros((dim_z, dim_x))
        self.R = np.eye(dim_z)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
        self.y = np.zeros(dim_z)
        self.S = np.zeros((dim_z, dim_z))


class ArmKalmanFilter:
    """Kalman filter of x = [q, q̇] (and d) of an :class:`ArmModel`.

    Use :meth:`predict` with the applied joint torques of the step, then :meth:`update`
    with the measurement vector z = [θ, θ̇] (+ [w″, ẇ″] at the gauges).
    """

    def __init__(self, model: ArmModel, config: FilterConfig, compiled: bool = True):
        config.validate()
        self.model = model
        self.config = config
        n, N = model.n_links, model.n_coordinates
        self.n_state = 2 * N
        self.n_dist = n if config.disturbance_states else 0
        dim_x = self.n_state + self.n_dist
        C = np.zeros((2 * n, 2 * N))
        C[:n, :n] = np.eye(n)
        C[n:, N : N + n] = np.eye(n)
        r = [config.r_position] * n + [config.r_velocity] * n
        if config.measurements == "joints+strain":
            S = model.kinematics.strain_matrix(list(config.gauges))
            G = S.shape[0]
            Cs = np.zeros((2 * G, 2 * N))
            Cs[:G, :N] = S
            Cs[G:, N:] = S
            C = np.vstack([C, Cs])
            r += [config.r_strain] * G + [config.r_strain_rate] * G
        self.H = np.hstack([C, np.zeros((C.shape[0], self.n_dist))])
        self.kf: Any
        if compiled:
            self.kf = FilterState(dim_x, self.H.shape[0])
        else:
            from filterpy.kalman import KalmanFilter  # the reference (slow to import)

            self.kf = KalmanFilter(dim_x=dim_x, dim_z=self.H.shape[0], dim_u=N)
        self.kf.H = self.H
        self.kf.R = np.diag(np.square(r))
        self.frozen = not model.params.physical or not config.relinearise
        self._discrete_cache: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self.nis = float("nan")
        self.rejected = 0
        self.reset()
        self.compiled = compiled
        if compiled:
            physical = model.params.physical
            self._dynamics = compiled_for(model, "mass_matrix_and_bias") if physical else None
            self._Q = self._process_noise()
            self._input = np.ascontiguousarray(model.input_matrix)
            self._model_arrays = (
                np.ascontiguousarray(model.stiffness),
                np.ascontiguousarray(model.damping),
                self._input,
            )
            self._warm_up()

    @property
    def dim_z(self) -> int:
        return int(self.H.shape[0])

    def reset(self, x0: FloatArray | None = None) -> None:
        """Back to x0 (default zero) with the initial covariance."""
        c, n, N = self.config, self.model.n_links, self.model.n_coordinates
        x = np.zeros(self.n_state + self.n_dist)
        if x0 is not None:
            x[: self.n_state] = x0
        self.kf.x = x
        p = [c.p0_theta] * n + [c.p0_v] * (N - n) + [c.p0_rate] * N + [c.p0_disturbance] * self.n_dist
        self.kf.P = np.diag(np.square(p))
        self.nis = float("nan")

    def reset_to_joints(self, theta: FloatArray, theta_dot: FloatArray) -> None:
        """Restart from measured joints: θ and θ̇ as given, the modes and their rates at
        zero (and no disturbance), with the initial covariance."""
        idx = self.model.index
        x0 = np.zeros(self.n_state)
        x0[idx.theta] = theta
        x0[idx.theta_dot] = theta_dot
        self.reset(x0)

    @property
    def x(self) -> FloatArray:
        """Posterior state estimate [q, q̇], shape ``(2N,)``."""
        return np.asarray(self.kf.x[: self.n_state])

    @property
    def disturbance(self) -> FloatArray:
        """Estimated joint torque disturbance [N·m] (empty without disturbance states)."""
        return np.asarray(self.kf.x[self.n_state :])

    @property
    def P(self) -> FloatArray:
        return np.asarray(self.kf.P)

    def _process_noise(self) -> FloatArray:
        """Q of one step: white acceleration noise on q̈ (mapped through M⁻¹ is not
        assumed: Qc is on q̈ itself) and the disturbances' random walk."""
        c, n, N = self.config, self.model.n_links, self.model.n_coordinates
        Qc = np.zeros(self.n_state + self.n_dist)
        Qc[N : N + n] = c.q_theta
        Qc[N + n : 2 * N] = c.q_v
        Qc[self.n_state :] = c.q_disturbance
        return np.asarray(np.diag(Qc) * c.dt, dtype=float)

    def _warm_up(self) -> None:
        """Compile (or load) the kernels now, not on the first step; the state is kept."""
        saved = (self.kf.x.copy(), self.kf.P.copy(), self.nis, self.rejected)
        try:
            self.predict(np.zeros(self.model.n_links))
            self.update(self.H @ self.kf.x)
        except Exception as exc:  # numba's errors have no common base a caller could name
            raise KernelCompileError(str(exc)) from exc
        self.kf.x, self.kf.P, self.nis, self.rejected = saved

    def discrete_model(
        self, q: FloatArray, M: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """F (dim_x²), B (dim_x × N) and Q of one step, linearised at q (cached when constant)."""
        if self.frozen:
            if self._discrete_cache is not None:
                return self._discrete_cache
            q, M = np.zeros(self.model.n_coordinates), None
        c, N = self.config, self.model.n_coordinates
        A, B = continuous_model(self.model, q, M)
        dim = self.n_state + self.n_dist
        Aa = np.zeros((dim, dim))
        Aa[: self.n_state, : self.n_state] = A
        Ba = np.zeros((dim, N))
        Ba[: self.n_state] = B
        if self.n_dist:
            Aa[: self.n_state, self.n_state :] = B @ self.model.input_matrix  # d enters as a joint torque
        if c.discretisation == "tustin":
            Ad, Bd = tustin(Aa, Ba, c.dt)
        else:
            Ad, Bd = zoh(Aa, Ba, c.dt)
        result = (np.asarray(Ad), np.asarray(Bd), self._process_noise())
        if self.frozen:
            self._discrete_cache = result
        return result

    def predict(self, tau: FloatArray) -> None:
        """Time update (5.85) with the joint torques applied over the step [N·m]."""
        if self.compiled:
            self._predict_compiled(np.asarray(tau, dtype=float))
            return
        idx = self.model.index
        x = self.x
        q, qd = x[idx.q], x[idx.qd]
        try:
            M, h = self.model.mass_matrix_and_bias(q, qd)
            if self.model.params.model != "constant_inertia":
                np.linalg.cholesky(M)  # a physical arm's inertia is positive definite at every q
            F, B, Q = self.discrete_model(q, M)
        except (np.linalg.LinAlgError, ValueError) as exc:
            # an estimate far outside the model's range (M singular): the filter cannot go on
            raise FilterError(f"prediction failed at this estimate: {exc}") from exc
        u = self.model.input_matrix @ np.asarray(tau, dtype=float) - h
        self.kf.predict(u=u, B=B, F=F, Q=Q)
        if not (np.all(np.isfinite(self.kf.x)) and np.all(np.isfinite(self.kf.P))):
            raise FilterError("prediction is not finite")

    def _predict_compiled(self, tau: FloatArray) -> None:
        idx, kf = self.model.index, self.kf
        x = kf.x
        if self._dynamics is None:  # constant M: F = G = 0, the model is cached
            F, B, Q = self.discrete_model(x[idx.q])
            u = self._input @ tau
        else:
            M, h = self._dynamics.mass_matrix_and_bias(x[idx.q], x[idx.qd])
            try:
                np.linalg.cholesky(M)  # a physical arm's inertia is positive definite at every q
            except np.linalg.LinAlgError as exc:
                raise FilterError(f"prediction failed at this estimate: {exc}") from exc
            if self.frozen or self.config.discretisation != "tustin":
                F, B, Q = self.discrete_model(x[idx.q], M)
            else:
                K, D, B_in = self._model_arrays
                F, B = kernels.relinearised(M, K, D, B_in, self.n_dist, self.config.dt)
                Q = self._Q
            u = self._input @ tau - h
        x_prior, P_prior, status = kernels.predict(x, kf.P, F, B, u, Q)
        kf.x, kf.P = x_prior, P_prior
        kf.x_prior, kf.P_prior = x_prior.copy(), P_prior.copy()
        if status != kernels.OK:
            raise FilterError("prediction is not finite")

    def update(self, z: FloatArray) -> bool:
        """Measurement update (5.84). Returns False when the Mahalanobis gate rejects z."""
        z = np.asarray(z, dtype=float)
        if z.shape != (self.dim_z,):
            raise FilterError(f"measurement must have {self.dim_z} entries, got {z.size}")
        if not np.all(np.isfinite(z)):
            raise FilterError("measurement is not finite")
        if self.compiled:
            return self._update_compiled(z)
        y = z - self.H @ self.kf.x
        S = self.H @ self.kf.P @ self.H.T + self.kf.R
        nis = float(y @ np.linalg.solve(S, y))
        self.nis = nis
        if self.config.gate > 0.0 and nis > self.config.gate:
            self.rejected += 1
            return False
        self.kf.update(z)
        if not np.all(np.isfinite(self.kf.x)):
            raise FilterError("update is not finite")
        P = 0.5 * (self.kf.P + self.kf.P.T)
        try:
            np.linalg.cholesky(P)
        except np.linalg.LinAlgError as exc:
            raise FilterError("covariance lost positive definiteness") from exc
        self.kf.P = P
        return True

    def _update_compiled(self, z: FloatArray) -> bool:
        kf = self.kf
        x, P, y, S, nis, status = kernels.update(kf.x, kf.P, z, self.H, kf.R, self.config.gate)
        self.nis = nis
        kf.y, kf.S = y, S
        if status == kernels.GATED:
            self.rejected += 1
            return False
        if status == kernels.NOT_FINITE:
            raise FilterError("update is not finite")
        if status == kernels.NOT_POSITIVE_DEFINITE:
            raise FilterError("covariance lost positive definiteness")
        kf.x, kf.P = x, P
        kf.x_post, kf.P_post = x.copy(), P.copy()
        return True

    def measurement(
        self,
        theta: FloatArray,
        theta_dot: FloatArray,
        strain: FloatArray | None = None,
        strain_rate: FloatArray | None = None,
    ) -> FloatArray:
        """Assemble z in the filter's order."""
        parts = [theta, theta_dot]
        if self.config.measurements == "joints+strain":
            if strain is None or strain_rate is None:
                raise FilterError("this filter needs strain and its rate")
            parts += [strain, strain_rate]
        return np.concatenate([np.asarray(p, dtype=float) for p in parts])

    @property
    def covariance_trace(self) -> float:
        return float(np.trace(self.kf.P))
