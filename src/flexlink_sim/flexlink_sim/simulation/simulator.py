"""The simulator core: one arm, stepped one control period at a time (pure numpy).

Per period of length ``dt`` the applied torque is the held command, saturated at
``max_effort``, plus the disturbance ``d_i(t) = c_i + a_i cos(ω_i t + φ_i) + n_i``. The
cosine part is evaluated continuously inside the integrator. ``n_i`` is seeded Gaussian
noise, held over the period. Measurements add seeded Gaussian noise per channel. A state
that is not finite, or that leaves the configured bounds, stops the integration
(``diverged``) until :meth:`Simulator.reset`.

The step runs the compiled kernel (:class:`flexlink_sim.compiled.dynamics.CompiledDynamics`, built
with the simulator; with a contact surface too) unless ``compiled=False``; the numpy form
is the reference the tests hold it to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.compiled.dynamics import CompiledDynamics, compiled_for, pack_contact
from flexlink_sim.model.checks import InvalidValueError, finite_vector
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import ArmModel, StateIndex, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.validity import Excursion, ValidityBound, ValidityWatch

__all__ = ["Disturbance", "Measurement", "MeasurementNoise", "SimConfig", "Simulator", "diverged"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Disturbance:
    """Joint torque disturbance d(t) = constant + amplitude·cos(frequency·t + phase) + noise [N·m]."""

    constant: FloatArray
    amplitude: FloatArray
    frequency: FloatArray  # [rad/s]
    phase: FloatArray  # [rad]
    noise_std: FloatArray

    @classmethod
    def none(cls, n: int) -> Disturbance:
        z = np.zeros(n)
        return cls(z, z, z, z, z)

    def validate(self, n: int) -> None:
        for name in ("constant", "amplitude", "frequency", "phase"):
            finite_vector(f"disturbance {name}", getattr(self, name), n)
        finite_vector("disturbance noise_std", self.noise_std, n, minimum=0.0)

    def deterministic(self, t: float) -> FloatArray:
        return np.asarray(self.constant + self.amplitude * np.cos(self.frequency * t + self.phase))


@dataclass(frozen=True)
class MeasurementNoise:
    """Standard deviations of the measurement noise per channel."""

    position: FloatArray  # (n,) [rad]
    velocity: FloatArray  # (n,) [rad/s]
    strain: FloatArray  # (G,) [1/m]
    strain_rate: FloatArray  # (G,) [1/(m s)]

    @classmethod
    def none(cls, n: int, n_gauges: int) -> MeasurementNoise:
        return cls(np.zeros(n), np.zeros(n), np.zeros(n_gauges), np.zeros(n_gauges))


@dataclass(frozen=True)
class SimConfig:
    """Everything a simulator run needs besides the model.

    Attributes:
        dt: control period [s]; substeps: RK4 steps per period.
        x0: initial state [q, q̇], shape ``(2N,)``.
        max_effort: actuator saturation per joint [N·m], shape ``(n,)``, > 0.
        gauges: (link index from 0, x [m]) of each strain gauge.
        max_abs_coordinate / max_abs_rate: divergence bounds on |q_k| and |q̇_k|.
        seed: seeds the disturbance and measurement noise.
        validity: the small-deflection model's range, watched on every step of a physical
            arm (:class:`flexlink_sim.model.validity.ValidityWatch`); None: not watched.
    """

    dt: float
    x0: FloatArray
    max_effort: FloatArray
    gauges: tuple[tuple[int, float], ...]
    disturbance: Disturbance
    noise: MeasurementNoise
    contact: ContactSurface | None = None
    substeps: int = 1
    max_abs_coordinate: float = 1e3
    max_abs_rate: float = 1e4
    seed: int = 0
    validity: ValidityBound | None = ValidityBound()


@dataclass(frozen=True)
class Measurement:
    """What the arm's sensors give at one instant (with noise)."""

    position: FloatArray
    velocity: FloatArray
    strain: FloatArray
    strain_rate: FloatArray


def diverged(
    x: FloatArray, index: StateIndex, max_abs_coordinate: float, max_abs_rate: float
) -> NDArray[np.bool_]:
    """Which of the states ``x`` (``(2N, B)``) have left the simulation: not finite, a modal
    coordinate beyond ``max_abs_coordinate`` or a rate beyond ``max_abs_rate``; ``(B,)``.
    The batched form of :meth:`Simulator.step`'s check (tests hold the two equal)."""
    bad = ~np.all(np.isfinite(x), axis=0)
    with np.errstate(invalid="ignore"):
        bad |= np.max(np.abs(x[index.q][index.v]), axis=0, initial=0.0) > max_abs_coordinate
        bad |= np.max(np.abs(x[index.qd]), axis=0) > max_abs_rate
    return np.asarray(bad)


class Simulator:
    """Steps an :class:`ArmModel` one control period at a time."""

    def __init__(self, model: ArmModel, config: SimConfig, compiled: bool = True):
        n, N = model.n_links, model.n_coordinates
        if not (np.isfinite(config.dt) and config.dt > 0.0):
            raise InvalidValueError(f"dt must be > 0, got {config.dt}")
        if config.substeps < 1:
            raise InvalidValueError(f"substeps must be >= 1, got {config.substeps}")
        finite_vector("initial state", config.x0, 2 * N)
        finite_vector("max_effort", config.max_effort, n, minimum=0.0)
        if np.any(config.max_effort <= 0.0):
            raise InvalidValueError("max_effort must be > 0")
        config.disturbance.validate(n)
        G = len(config.gauges)
        finite_vector("noise position", config.noise.position, n, minimum=0.0)
        finite_vector("noise velocity", config.noise.velocity, n, minimum=0.0)
        finite_vector("noise strain", config.noise.strain, G, minimum=0.0)
        finite_vector("noise strain_rate", config.noise.strain_rate, G, minimum=0.0)
        self.model = model
        self.config = config
        self.strain_matrix = model.kinematics.strain_matrix(list(config.gauges))
        self._sensor_rng = np.random.default_rng([config.seed, 1])
        self._disturbance_rng = np.random.default_rng([config.seed, 2])
        self.step_index = 0
        self.x = np.array(config.x0, dtype=float)
        self.applied_effort = np.zeros(n)
        #: steps whose command the saturation changed, and the last such change:
        #: (joint index, commanded [N·m], applied [N·m])
        self.saturated_steps = 0
        self.last_saturation: tuple[int, float, float] | None = None
        self.diverged: str | None = None
        #: the simulated time [s] of the step whose state left the bounds, while diverged
        self.diverged_at: float | None = None
        self.compiled: CompiledDynamics | None = None
        if compiled:
            self.compiled = compiled_for(model, "rk4", "tip")
        self._contact = None if config.contact is None else pack_contact(config.contact)
        #: the validity watch (physical arms: the book's coordinates are not deflections)
        self.validity: ValidityWatch | None = None
        if config.validity is not None and model.params.physical:
            self.validity = ValidityWatch(model.kinematics, config.validity)
        #: the last step's change of side of the validity range (step 0: x0), else None
        self.excursion: Excursion | None = None
        if self.validity is not None:
            self.excursion = self.validity.check(0, 0.0, self.x[: model.n_coordinates])
        d = config.disturbance
        self._disturbance_rows = np.array([d.constant, d.amplitude, d.frequency, d.phase], dtype=float)

    @property
    def time(self) -> float:
        """Simulated time of the current state [s] (k·dt)."""
        return self.step_index * self.config.dt

    def reset(self) -> None:
        """Back to x0 (time runs on, so no clock goes backwards); clears divergence."""
        self.x = np.array(self.config.x0, dtype=float)
        self.applied_effort = np.zeros(self.model.n_links)
        self.diverged = None
        self.diverged_at = None

    def saturate(self, tau: FloatArray) -> FloatArray:
        limit = self.config.max_effort
        return np.minimum(np.maximum(tau, -limit), limit)

    def _derivative(self, t: float, x: FloatArray, tau: FloatArray, noise: FloatArray) -> FloatArray:
        applied = tau + self.config.disturbance.deterministic(t) + noise
        return dynamics(t, x, applied, self.model, self.config.contact)

    def step(self, tau_command: FloatArray) -> bool:
        """Advance one period with the (saturated) command held. False if diverged."""
        self.excursion = None
        if self.diverged is not None:
            self.step_index += 1
            return False
        commanded = np.asarray(tau_command, dtype=float)
        tau = self.saturate(commanded)
        if np.any(tau != commanded):
            i = int(np.argmax(np.abs(commanded - tau)))
            self.saturated_steps += 1
            self.last_saturation = (i, float(commanded[i]), float(tau[i]))
        self.applied_effort = tau
        noise = self.config.disturbance.noise_std * self._disturbance_rng.standard_normal(self.model.n_links)
        h = self.config.dt / self.config.substeps
        t0 = self.time
        x = self.x
        reason = None
        if self.compiled is not None:
            rows, substeps = self._disturbance_rows, self.config.substeps
            x, ok = self.compiled.rk4(x, tau, noise, rows, t0, h, substeps, self._contact)
            if not ok:
                reason = "inertia matrix M(q) is not positive definite"
        else:
            for s in range(self.config.substeps):
                x = rk4_step(self._derivative, t0 + s * h, x, h, tau, noise)
        self.step_index += 1
        reason = self._divergence(x) or reason
        if reason is not None:
            self.diverged, self.diverged_at = reason, self.time
            return False
        self.x = x
        if self.validity is not None:
            self.excursion = self.validity.check(self.step_index, self.time, x[: self.model.n_coordinates])
        return True

    def _divergence(self, x: FloatArray) -> str | None:
        idx = self.model.index
        a = np.abs(x)
        v_max = float(a[idx.q][idx.v].max(initial=0.0))
        rate_max = float(a[idx.qd].max())
        # one comparison each on the fast path (NaN compares False, so it falls through)
        fast_ok = v_max <= self.config.max_abs_coordinate and rate_max <= self.config.max_abs_rate
        if fast_ok and float(a[idx.q][idx.theta].max()) < np.inf:
            return None
        if not np.all(np.isfinite(x)):
            return "state is not finite"
        if v_max > self.config.max_abs_coordinate:
            bound = self.config.max_abs_coordinate
            return f"modal coordinate {v_max:.3g} beyond max_abs_coordinate {bound:g}"
        return f"rate {rate_max:.3g} beyond max_abs_rate {self.config.max_abs_rate:g}"

    def measure(self) -> Measurement:
        """Joint angles and rates and gauge strain of the current state, with noise (one
        draw of n + n + G + G normals per call, in that order)."""
        idx, noise = self.model.index, self.config.noise
        q, qd = self.x[idx.q], self.x[idx.qd]
        C = self.strain_matrix
        n, G = noise.position.size, noise.strain.size
        w = self._sensor_rng.standard_normal(2 * n + 2 * G)
        return Measurement(
            position=q[idx.theta] + noise.position * w[:n],
            velocity=qd[idx.theta] + noise.velocity * w[n : 2 * n],
            strain=C @ q + noise.strain * w[2 * n : 2 * n + G],
            strain_rate=C @ qd + noise.strain_rate * w[2 * n + G :],
        )

    def tip(self) -> tuple[FloatArray, FloatArray]:
        """Tip position [m] and the contact force of the tip on the surface [N] (zero without one)."""
        idx = self.model.index
        q, qd = self.x[idx.q], self.x[idx.qd]
        if self.config.contact is None:
            return self.model.kinematics.tip_position(q), np.zeros(2)
        if self.compiled is not None:
            p, J = self.compiled.tip(q)
            return p, self.config.contact.force(p, J @ qd)
        p, _, force = self.model.tip_contact(q, qd, self.config.contact)
        return p, (force if force is not None else np.zeros(2))
