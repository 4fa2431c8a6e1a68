"""B copies of one arm, each with its own stiffness, damping and payload, stepped
together: the batched core of a Monte Carlo study.

Arrays put the coordinates first and the arms last, as ``solve_ivp(..., vectorized=True)``
does: states ``(2N, B)``, torques ``(n, B)``. Per-arm variations of the nominal preset:

* ``stiffness_scale`` (n, B): EI of link i times this. The mode shapes depend on the
  mass ratios only, so K_i scales exactly, and so does each mode's ω ∝ √EI.
* ``damping_scale`` (n, B): the modal damping ratio ζ of link i times this; with
  D_i = 2 ζ ω ρL (model.py) the damping also follows √(stiffness_scale).
* ``payload_mass`` (B,) [kg]: M and h are affine in the payload mass, so
  ``M = M_nominal + (m − m_nominal) M_unit`` with M_unit the expansion of a 1 kg point at
  the tip. The mode shapes stay those of the nominal payload: they are admissible
  functions of the changed arm (a Ritz basis), not its exact eigenfunctions, which is
  what the assumed-modes method allows; the error is second order in the change.
* ``hub_inertia`` (n, B) [kg·m²]: hub i's rotary inertia J_i enters M as J_i a_i a_iᵀ,
  a_i the row of the kinematics' angle map that gives the hub's absolute angle (5.3):
  M is affine in each J_i, so ``M = M_nominal + Σ_i (J_i − J_i,nominal) a_i a_iᵀ``, with
  the nominal mode shapes as for the payload.

Every variation is exact for the model it describes; nothing is linearised.
:meth:`ArmPopulation.rollout` steps every arm through a recorded torque sequence in one
compiled call and returns linear outputs of the states: what an identification compares
with a bag (:mod:`flexlink_sim.simulation.identification`).

By default :meth:`ArmPopulation.step` runs the compiled kernel
(:mod:`flexlink_sim.compiled.batch`, numba; built with the population); ``compiled=False``
steps :meth:`ArmPopulation.dynamics` with numpy, the reference the tests hold it to.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.compiled.jit import KernelCompileError
from flexlink_sim.model.dynamics import ArmModel, AssumedModesModel, ConstantInertiaModel
from flexlink_sim.model.expansion import InertiaExpansion, cholesky_solve
from flexlink_sim.model.integrators import rk4_step

__all__ = ["ArmPopulation", "SineDisturbance"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SineDisturbance:
    """Joint torque disturbance ``a cos(ω t + φ)`` per joint and arm, each ``(n, B)`` [N·m, rad/s, rad]."""

    amplitude: FloatArray
    frequency: FloatArray
    phase: FloatArray

    def at(self, t: float, arms: slice = slice(None)) -> FloatArray:
        return np.asarray(
            self.amplitude[:, arms] * np.cos(self.frequency[:, arms] * t + self.phase[:, arms]), dtype=float
        )


class ArmPopulation:
    """B variants of ``model``'s arm (see the module docstring for what may vary).

    Args:
        model: the nominal arm.
        size: B, the number of arms.
        stiffness_scale: ``(n, B)``, default ones.
        damping_scale: ``(n, B)``, default ones.
        payload_mass: ``(B,)`` [kg], default the preset's; only for assumed-modes models.
        hub_inertia: ``(n, B)`` [kg·m²], default the preset's; only for assumed-modes models.
        chunk: arms per block in :meth:`step`; blocks of a few hundred arms stay in the
            CPU cache (compiled: best at 128–512 here, 256 the fastest; numpy: 256–1024).
        compiled: step with the compiled kernel (default) or with numpy.

    Raises:
        ValueError: a variation has the wrong shape, is not finite, or is not positive
            (payload: negative), or a payload variation is asked of the book's model.
        KernelCompileError: numba could not build the kernel (``compiled=True``).
    """

    def __init__(
        self,
        model: ArmModel,
        size: int,
        stiffness_scale: FloatArray | None = None,
        damping_scale: FloatArray | None = None,
        payload_mass: FloatArray | None = None,
        hub_inertia: FloatArray | None = None,
        chunk: int = 256,
        compiled: bool = True,
    ):
        if size < 1 or chunk < 1:
            raise ValueError(f"size and chunk must be >= 1, got {size} and {chunk}")
        self.model, self.size, self.chunk = model, int(size), int(chunk)
        n, N = model.n_links, model.n_coordinates
        ones = np.ones((n, size))
        k_scale = self._check(
            "stiffness_scale", ones if stiffness_scale is None else stiffness_scale, (n, size)
        )
        d_scale = self._check("damping_scale", ones if damping_scale is None else damping_scale, (n, size))
        row_link = np.full(N, -1)
        for i, vs in enumerate(model.kinematics.v_slices):
            row_link[vs] = i
        rows = np.ones((N, size))
        self.stiffness_rows = np.where(row_link[:, None] >= 0, k_scale[row_link], rows)
        self.damping_rows = np.where(row_link[:, None] >= 0, (d_scale * np.sqrt(k_scale))[row_link], rows)
        self.payload_delta: FloatArray | None = None
        self._unit: InertiaExpansion | None = None
        if payload_mass is not None:
            if not isinstance(model, AssumedModesModel):
                raise ValueError("payload variations need an assumed-modes model (the book's M is given)")
            m = self._check("payload_mass", payload_mass, (size,), positive=False)
            self.payload_delta = m - model.params.payload_mass
            self._unit = model.unit_payload_expansion()
        #: the arms' added constant inertia Σ_i δJ_i a_i a_iᵀ ``(N, N, B)``, or None
        self.rotary_delta: FloatArray | None = None
        if hub_inertia is not None:
            if not isinstance(model, AssumedModesModel):
                raise ValueError("hub inertia variations need an assumed-modes model (the book's M is given)")
            J = self._check("hub_inertia", hub_inertia, (n, size), positive=False)
            delta_J = J - np.asarray(model.params.hub_inertia, dtype=float)[:, None]
            A = model.kinematics.angle_map[:n]
            self.rotary_delta = np.einsum("ib,ir,ic->rcb", delta_J, A, A)
        self.compiled = compiled
        self._blocks: list[tuple[slice, tuple[Any, ...]]] = []
        if compiled:
            self._blocks = [
                (arms, self.kernel_model(arms))
                for arms in (
                    slice(start, min(start + self.chunk, self.size))
                    for start in range(0, self.size, self.chunk)
                )
            ]
            self._warm_up()

    def kernel_model(self, arms: slice) -> tuple[Any, ...]:
        """The arms ``arms`` in the layout of :func:`flexlink_sim.compiled.batch.population_rk4`."""
        from flexlink_sim.compiled.batch import pack_sparse  # numba is imported on first use

        model = self.model
        n, N = model.n_links, model.n_coordinates
        b = len(range(self.size)[arms])
        expansion = model.expansion if isinstance(model, AssumedModesModel) else None
        E, S = pack_sparse(expansion, n, N)
        E_unit, S_unit = pack_sparse(self._unit, n, N)
        delta = np.zeros(b) if self.payload_delta is None else self.payload_delta[arms]
        if isinstance(model, ConstantInertiaModel):
            kind, Minv = 1, np.linalg.inv(model.mass_matrix(np.zeros(N)))
        else:
            kind, Minv = 0, np.zeros((N, N))

        def c(a: NDArray[np.floating[Any]]) -> FloatArray:
            return np.ascontiguousarray(a, dtype=np.float64)

        return (
            kind,
            E,
            S,
            E_unit,
            S_unit,
            self._unit is not None,
            c(delta),
            c(self.stiffness_rows[:, arms]),
            c(self.damping_rows[:, arms]),
            c(model.input_matrix),
            c(model.damping),
            c(model.stiffness),
            c(Minv),
            self.rotary_delta is not None,
            c(np.zeros((N, N, b)) if self.rotary_delta is None else self.rotary_delta[:, :, arms]),
        )

    def _warm_up(self) -> None:
        """Compile (or load) the kernel now, on a copy of the first block at rest."""
        from flexlink_sim.compiled.batch import population_rk4

        arms, block = self._blocks[0]
        b = len(range(self.size)[arms])
        n, N = self.model.n_links, self.model.n_coordinates
        zeros = np.zeros((n, b))
        try:
            population_rk4(np.zeros((2 * N, b)), zeros, (zeros, zeros, zeros), 0.0, 1e-3, block)
        except Exception as exc:  # numba's errors have no common base a caller could name
            raise KernelCompileError(str(exc)) from exc

    @staticmethod
    def _check(name: str, value: FloatArray, shape: tuple[int, ...], positive: bool = True) -> FloatArray:
        a = np.asarray(value, dtype=float)
        if a.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)) or (np.any(a <= 0.0) if positive else np.any(a < 0.0)):
            raise ValueError(f"{name} must be finite and {'> 0' if positive else '>= 0'}")
        return a

    def dynamics(self, t: float, x: FloatArray, u: FloatArray, arms: slice = slice(None)) -> FloatArray:
        """ẋ of the arms ``arms`` at state x ``(2N, b)`` under joint torques u ``(n, b)``."""
        model, idx = self.model, self.model.index
        q, qd = x[idx.q], x[idx.qd]
        M, h = model.mass_matrix_and_bias(q, qd)
        if self._unit is not None and self.payload_delta is not None:
            M_unit, h_unit = self._unit.mass_matrix_and_bias(q, qd)
            delta = self.payload_delta[arms]
            M = M + delta * M_unit
            h = h + delta * h_unit
        if self.rotary_delta is not None:
            M = M + self.rotary_delta[:, :, arms]
        rhs = (
            model.input_matrix @ u
            - h
            - self.damping_rows[:, arms] * (model.damping @ qd)
            - self.stiffness_rows[:, arms] * (model.stiffness @ q)
        )
        if M.ndim == 2:  # the book's constant M
            return np.concatenate([qd, np.linalg.solve(M, rhs)])
        return np.concatenate([qd, cholesky_solve(M, rhs)])

    def step(
        self, t: float, x: FloatArray, u: FloatArray, dt: float, disturbance: SineDisturbance | None = None
    ) -> FloatArray:
        """One RK4 step of every arm with u ``(n, B)`` held and the disturbance added.

        Raises:
            numpy.linalg.LinAlgError: some arm's M(q) is not positive definite.
        """
        if self.compiled:
            return self._step_compiled(t, x, u, dt, disturbance)
        out = np.empty_like(x)
        for start in range(0, self.size, self.chunk):
            arms = slice(start, min(start + self.chunk, self.size))
            out[:, arms] = rk4_step(self._derivative, t, x[:, arms], dt, u[:, arms], arms, disturbance)
        return out

    def _step_compiled(
        self, t: float, x: FloatArray, u: FloatArray, dt: float, disturbance: SineDisturbance | None
    ) -> FloatArray:
        from flexlink_sim.compiled.batch import population_rk4

        out = np.empty_like(x)
        for arms, block in self._blocks:
            if disturbance is None:
                zeros = np.zeros_like(u[:, arms])
                sine = (zeros, zeros, zeros)
            else:
                d = disturbance
                sine = (d.amplitude[:, arms], d.frequency[:, arms], d.phase[:, arms])
            out[:, arms], ok = population_rk4(x[:, arms], u[:, arms], sine, t, dt, block)
            if not ok:
                raise np.linalg.LinAlgError("matrix is not positive definite")
        return out

    def rollout(self, x0: FloatArray, tau: FloatArray, dt: FloatArray, C: FloatArray) -> FloatArray:
        """Every arm from x0 ``(2N, B)`` through T steps, step k of size dt[k] [s]
        ``(T,)`` under the torque τ[k] ``(T, n)`` held (the same for every arm, no
        disturbance): the outputs y_k = C x_k ``(T + 1, O, B)`` for k = 0 … T, C
        ``(O, 2N)``. Compiled: one call per block of arms; else :meth:`step` in a loop
        (the reference).

        Raises:
            ValueError: the shapes do not fit, or a step is not finite and > 0.
            numpy.linalg.LinAlgError: some arm's M(q) is not positive definite (the
                message gives the step).
        """
        N2 = 2 * self.model.n_coordinates
        x0, tau, dt, C = (np.asarray(a, dtype=float) for a in (x0, tau, dt, C))
        T = dt.shape[0] if dt.ndim == 1 else -1
        if (
            x0.shape != (N2, self.size)
            or tau.shape != (T, self.model.n_links)
            or C.ndim != 2
            or C.shape[1] != N2
        ):
            raise ValueError(
                f"rollout needs x0 {(N2, self.size)}, tau (T, {self.model.n_links}), dt (T,), C (O, {N2}); "
                f"got {x0.shape}, {tau.shape}, {dt.shape}, {C.shape}"
            )
        if not (np.all(np.isfinite(dt)) and np.all(dt > 0.0)):
            raise ValueError("rollout steps dt must be finite and > 0")
        out = np.empty((T + 1, C.shape[0], self.size))
        if self.compiled:
            from flexlink_sim.compiled.batch import population_rollout

            for arms, block in self._blocks:
                out[:, :, arms], done = population_rollout(x0[:, arms], tau, dt, C, block)
                if done < T:
                    raise np.linalg.LinAlgError(f"matrix is not positive definite at step {done}")
            return out
        x = x0
        out[0] = C @ x
        for k in range(T):
            x = self.step(0.0, x, np.repeat(tau[k][:, None], self.size, axis=1), float(dt[k]))
            out[k + 1] = C @ x
        return out

    def _derivative(
        self, t: float, x: FloatArray, u: FloatArray, arms: slice, disturbance: SineDisturbance | None
    ) -> FloatArray:
        applied = u if disturbance is None else u + disturbance.at(t, arms)
        return self.dynamics(t, x, applied, arms)
