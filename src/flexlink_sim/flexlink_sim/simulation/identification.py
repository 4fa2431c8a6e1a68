"""Grey-box identification of an arm's physical parameters from a recording, by output
error (pure: numpy, scipy and the batched core; no ROS).

The model is simulated under the recorded torques from the recorded initial state, and
the weighted difference between its outputs and the measurements is minimised over the
free parameters with :func:`scipy.optimize.least_squares`:

    min_p  Σ_k Σ_c ((y_c(t_k; p) − ỹ_c,k) / σ_c)²

* Outputs y: the joint angles θ and rates θ̇ and the strain w″ at each gauge (the
  channels the bag has). σ_c is each channel's noise floor, estimated from the
  measurement itself (:func:`noise_floor`) unless given.
* The simulation: the recorded effort e_k is the torque applied over (t_{k−1}, t_k]
  (``joint_states`` effort), held over the step; one RK4 step per sample, as the
  simulator steps. The model is rebuilt at every iterate (its mode shapes are those of
  the parameters), and the Jacobian's perturbations are arms of one
  :class:`~flexlink_sim.simulation.population.ArmPopulation` about it (the perturbed arms
  keep the iterate's mode shapes: a Ritz basis, exact to first order in the step), all
  stepped through the bag by one compiled call (:meth:`ArmPopulation.rollout`).
* The initial joint angles and rates are estimated with the parameters (nuisance
  parameters, as MATLAB's ``greyest`` does with ``InitialState: estimate``): a noisy first
  sample would otherwise bias everything. The modes start at rest, at the static
  deflection of the initial pose (zero without gravity): record from rest.
* A free parameter is a robot-file key: ``key[i]`` one entry (0-based), ``key`` every
  entry of a per-link or per-joint key times one factor. Each is fitted as a factor on
  its start value (so the start value must be > 0). Free: :data:`FREE_KEYS`.
* Standard errors from the Jacobian and the residual: cov = s² (JᵀJ)⁻¹ with s² the
  residual's variance per degree of freedom (≈ 1 when the weights are the noise). They
  hold for white measurement noise and a model of the right structure; with unmodelled
  dynamics the residual is coloured and they are optimistic.

What cannot be identified is refused before the fit: a set whose Jacobian at the start
is near-singular (its scaled columns' condition number above :data:`MAX_CONDITION`) is
named, with the parameters that cannot be told apart.
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConfigurationError, FlexlinkError
from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.modal import static_deflection
from flexlink_sim.model.params import PHYSICAL_BOUNDS, RobotParams
from flexlink_sim.simulation.population import ArmPopulation

__all__ = [
    "FREE_KEYS",
    "MAX_CONDITION",
    "Estimate",
    "FreeParameter",
    "Identification",
    "IdentificationError",
    "NotConvergedError",
    "Recording",
    "UnidentifiableError",
    "Validation",
    "estimates_table",
    "identify",
    "noise_floor",
    "validate",
    "with_free",
]

FloatArray = NDArray[np.float64]

#: the robot keys a fit may free: what each is, its units, and its valid range
FREE_KEYS: dict[str, tuple[str, str, tuple[float, float]]] = {
    "link_flexural_rigidity": ("per link", "N m^2", PHYSICAL_BOUNDS["link_flexural_rigidity"]),
    "modal_damping_ratio": ("per link", "", (1e-6, 0.99)),
    "hub_inertia": ("per joint", "kg m^2", (1e-9, PHYSICAL_BOUNDS["hub_inertia"][1])),
    "payload_mass": ("scalar", "kg", (1e-9, PHYSICAL_BOUNDS["payload_mass"][1])),
}
#: the largest condition number of the scaled Jacobian a fit accepts: beyond, some
#: combination of the free parameters changes the outputs by less than 1e-8 of another
MAX_CONDITION = 1e8
#: relative step of the Jacobian's forward differences on each factor
FACTOR_STEP = 1e-4
#: absolute steps on the initial joint angles [rad] and rates [rad/s]
STATE_STEP = (1e-5, 1e-4)
#: a time step more than this times the median is a gap in the recording
GAP_RATIO = 1.5


class IdentificationError(ConfigurationError):
    """The recording or the request cannot give a fit (one line says why); nothing was
    fitted."""


class UnidentifiableError(IdentificationError):
    """The free parameters cannot be told apart from this recording; ``names``: those that
    the Jacobian's near-null direction mixes."""

    def __init__(self, message: str, names: Sequence[str]):
        super().__init__(message)
        self.names = tuple(names)


class NotConvergedError(FlexlinkError):
    """The optimiser stopped before it converged (a fit that ran and failed);
    ``reached``: the factors of the parameters then."""

    def __init__(self, message: str, reached: Mapping[str, float]):
        super().__init__(message)
        self.reached = dict(reached)


@dataclass(frozen=True)
class Recording:
    """A run's measurements, sample k at ``t[k]``.

    Attributes:
        t: times [s] ``(K,)``, increasing, evenly enough (no gap beyond :data:`GAP_RATIO`).
        theta, theta_dot: joint angles [rad] and rates [rad/s] ``(K, n)``.
        effort: the torque applied over (t[k−1], t[k]] [N·m] ``(K, n)`` (row 0 unused).
        strain: curvature w″ [1/m] at each gauge ``(K, G)`` (NaN: not measured then), or None.
        gauges: (link from 0, abscissa [m]) of each gauge, ``(G,)``.
    """

    t: FloatArray
    theta: FloatArray
    theta_dot: FloatArray
    effort: FloatArray
    strain: FloatArray | None = None
    gauges: tuple[tuple[int, float], ...] = ()

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        K = t.shape[0] if t.ndim == 1 else 0
        if K < 3:
            raise IdentificationError(f"a recording needs 3 samples at least, got {t.shape}")
        n = np.shape(self.theta)[1] if np.ndim(self.theta) == 2 else 0
        for name in ("theta", "theta_dot", "effort"):
            if np.shape(getattr(self, name)) != (K, n) or n == 0:
                raise IdentificationError(
                    f"{name} must be (K, n) = ({K}, n), got {np.shape(getattr(self, name))}"
                )
            if not np.all(np.isfinite(getattr(self, name)[1:] if name == "effort" else getattr(self, name))):
                raise IdentificationError(f"{name} has values that are not finite")
        if self.strain is not None and np.shape(self.strain) != (K, len(self.gauges)):
            raise IdentificationError(
                f"strain must be (K, G) = ({K}, {len(self.gauges)}), got {np.shape(self.strain)}"
            )
        dt = np.diff(t)
        if not np.all(dt > 0):
            raise IdentificationError("the times must increase")
        median = float(np.median(dt))
        worst = int(np.argmax(dt))
        if dt[worst] > GAP_RATIO * median:
            raise IdentificationError(
                f"the recording has a gap of {dt[worst]:.4g} s at t = {t[worst]:.4g} s (the steps are "
                f"{median:.4g} s): the torque applied in it is not recorded"
            )

    @property
    def n_joints(self) -> int:
        return int(np.shape(self.theta)[1])

    def channels(self) -> tuple[list[str], FloatArray]:
        """The channel names and the measurements ``(K, C)``: θ, θ̇, then strain."""
        n = self.n_joints
        names = [f"theta{i + 1}" for i in range(n)] + [f"theta_dot{i + 1}" for i in range(n)]
        columns = [self.theta, self.theta_dot]
        if self.strain is not None:
            names += [f"strain{g + 1}" for g in range(len(self.gauges))]
            columns.append(self.strain)
        return names, np.hstack(columns)


def noise_floor(y: FloatArray) -> FloatArray:
    """Each column's white-noise standard deviation ``(C,)`` from its fourth differences
    (variance 70 σ² for white noise; a smooth signal sampled fast contributes (ω dt)⁴ of
    its own, nothing at the rates of these arms), NaNs left out."""
    d4 = np.diff(np.asarray(y, dtype=float), 4, axis=0)
    return np.asarray(np.sqrt(np.nanmean(d4**2, axis=0) / 70.0))


@dataclass(frozen=True)
class FreeParameter:
    """A free robot key: ``index`` None frees every entry by one common factor."""

    key: str
    index: int | None = None

    @property
    def name(self) -> str:
        return self.key if self.index is None else f"{self.key}[{self.index}]"

    @property
    def units(self) -> str:
        return FREE_KEYS[self.key][1]

    @classmethod
    def parse(cls, text: str, params: RobotParams) -> FreeParameter:
        """``key`` or ``key[i]``, checked against the arm.

        Raises:
            IdentificationError: unknown key, not a free one, index out of range, or a
                start value of 0 (a factor cannot move it).
        """
        m = re.fullmatch(r"\s*([a-z_]+)\s*(?:\[\s*(\d+)\s*\])?\s*", text)
        if m is None:
            raise IdentificationError(
                f"{text!r}: a free parameter is KEY or KEY[i] (free: {', '.join(FREE_KEYS)})"
            )
        key, index = m.group(1), None if m.group(2) is None else int(m.group(2))
        if key not in FREE_KEYS:
            raise IdentificationError(
                f"{key}: not a parameter the fit can free (free: {', '.join(FREE_KEYS)})"
            )
        size = len(_entries(params, key))
        if FREE_KEYS[key][0] == "scalar" and index is not None:
            raise IdentificationError(f"{key}: a single value, it takes no index")
        if index is not None and index >= size:
            raise IdentificationError(f"{key}[{index}]: the arm has {size} entries (0 … {size - 1})")
        free = cls(key, index)
        if any(v <= 0.0 for v in free.start(params)):
            raise IdentificationError(
                f"{free.name}: its start value is 0, and the fit scales it; give a start value > 0"
            )
        return free

    def start(self, params: RobotParams) -> tuple[float, ...]:
        values = _entries(params, self.key)
        return values if self.index is None else (values[self.index],)

    def overlaps(self, other: FreeParameter) -> bool:
        return self.key == other.key and (
            self.index is None or other.index is None or self.index == other.index
        )


def _entries(params: RobotParams, key: str) -> tuple[float, ...]:
    if key == "link_flexural_rigidity":
        return tuple(float(link.flexural_rigidity or 0.0) for link in params.links)
    if key == "modal_damping_ratio":
        return tuple(float(link.damping_ratio) for link in params.links)
    if key == "hub_inertia":
        return tuple(float(j) for j in params.hub_inertia)
    return (float(params.payload_mass),)


def with_free(
    params: RobotParams, free: Sequence[FreeParameter], factors: Sequence[float] | FloatArray
) -> RobotParams:
    """``params`` with each free parameter's entries times its factor, clipped to the
    key's valid range."""
    values = {key: list(_entries(params, key)) for key in FREE_KEYS}
    for f, s in zip(free, factors, strict=True):
        lo, hi = FREE_KEYS[f.key][2]
        entries = range(len(values[f.key])) if f.index is None else (f.index,)
        for i in entries:
            values[f.key][i] = float(np.clip(values[f.key][i] * s, lo, hi))
    links = tuple(
        dataclasses.replace(link, flexural_rigidity=ei, damping_ratio=zeta)
        for link, ei, zeta in zip(
            params.links, values["link_flexural_rigidity"], values["modal_damping_ratio"], strict=True
        )
    )
    return dataclasses.replace(
        params, links=links, hub_inertia=tuple(values["hub_inertia"]), payload_mass=values["payload_mass"][0]
    )


@dataclass(frozen=True)
class Estimate:
    """One free parameter's result: its entries' start and fitted values and standard
    errors (units of the key), and the fitted factor on the start with its standard error."""

    name: str
    units: str
    start: tuple[float, ...]
    value: tuple[float, ...]
    standard_error: tuple[float, ...]
    factor: float
    factor_se: float


@dataclass(frozen=True)
class Identification:
    """A converged fit.

    Attributes:
        params: the fitted arm (the start's other keys unchanged).
        estimates: one per free parameter, in the order asked.
        correlation: of the free parameters' estimates ``(p, p)``.
        initial_theta, initial_theta_dot: the estimated initial joint angles and rates ``(n,)``.
        channels: the fitted channels' names ``(C,)``; noise: their noise floor σ ``(C,)``.
        rms_start, rms: each channel's output-error RMS at the start and fitted ``(C,)``
            (channel units).
        simulated: the fitted model's outputs ``(K, C)``; measured: the recording's.
        t: the times ``(K,)`` [s].
        condition: the scaled Jacobian's condition number at the start.
        rollouts: model simulations of the whole recording (one per arm of each batch,
            the cost of the fit); evaluations: the optimiser's residuals; jacobians: its
            Jacobians and the identifiability check's; wall_s: the fit's wall time.
        message: the optimiser's reason to stop.
    """

    params: RobotParams
    estimates: tuple[Estimate, ...]
    correlation: FloatArray
    initial_theta: FloatArray
    initial_theta_dot: FloatArray
    channels: tuple[str, ...]
    noise: FloatArray
    rms_start: FloatArray
    rms: FloatArray
    simulated: FloatArray
    measured: FloatArray
    t: FloatArray
    condition: float
    rollouts: int
    evaluations: int
    jacobians: int
    wall_s: float
    message: str


@dataclass(frozen=True)
class Validation:
    """A model's output error on a recording it was not fitted to (its initial state
    estimated): per channel the RMS (channel units) and the noise floor σ."""

    channels: tuple[str, ...]
    rms: FloatArray
    noise: FloatArray
    simulated: FloatArray
    measured: FloatArray
    t: FloatArray

    @property
    def ratio(self) -> FloatArray:
        """RMS / σ per channel: ~1 is a model that explains all but the noise."""
        return np.asarray(self.rms / self.noise)


class _Problem:
    """The output-error problem: x = [factors (p), θ₀ (n), θ̇₀ (n)]."""

    def __init__(
        self,
        recording: Recording,
        start: RobotParams,
        free: Sequence[FreeParameter],
        noise: FloatArray | None,
    ):
        self.rec, self.start, self.free = recording, start, tuple(free)
        names, y = recording.channels()
        self.names = tuple(names)
        self.measured = y
        sigma = noise_floor(y) if noise is None else np.asarray(noise, dtype=float)
        if sigma.shape != (y.shape[1],):
            raise IdentificationError(f"noise needs one value per channel ({', '.join(names)})")
        # a noise-free channel still weighs: its floor is a billionth of its spread (or 1e-15)
        self.noise = np.maximum(sigma, np.maximum(1e-9 * np.nanstd(y, axis=0), 1e-15))
        self.mask = np.isfinite(y)
        self.dt = np.diff(recording.t)
        self.tau = np.asarray(recording.effort[1:], dtype=float)
        self.rollouts = 0

    @property
    def n(self) -> int:
        return self.rec.n_joints

    def x0(self) -> FloatArray:
        return np.concatenate([np.ones(len(self.free)), self.rec.theta[0], self.rec.theta_dot[0]])

    def simulate(self, x: FloatArray, jacobian: bool) -> tuple[FloatArray, list[float]]:
        """Outputs ``(K, C, B)``: column 0 at x, then (with ``jacobian``) one per
        perturbed entry of x; and the perturbations' sizes."""
        p, n = len(self.free), self.n
        params = with_free(self.start, self.free, x[:p])
        model = build_model(params)
        N = model.n_coordinates
        B = 1 + (p + 2 * n if jacobian else 0)
        k_scale, d_scale = np.ones((n, B)), np.ones((n, B))
        payload = np.full(B, params.payload_mass)
        hub = np.repeat(np.asarray(params.hub_inertia, dtype=float)[:, None], B, axis=1)
        x0 = np.zeros((2 * N, B))
        x0[:n] = x[p : p + n, None]
        x0[N : N + n] = x[p + n :, None]
        x0[n:N] = static_deflection(model, x[p : p + n])[:, None]
        steps: list[float] = []
        for j, f in enumerate(self.free if jacobian else ()):
            b, h = 1 + j, FACTOR_STEP
            rows = slice(None) if f.index is None else slice(f.index, f.index + 1)
            if f.key == "link_flexural_rigidity":
                k_scale[rows, b] *= 1.0 + h
            elif f.key == "modal_damping_ratio":
                d_scale[rows, b] *= 1.0 + h
            elif f.key == "hub_inertia":
                hub[rows, b] *= 1.0 + h
            else:
                payload[b] *= 1.0 + h
            steps.append(h * x[j])
        for i in range(2 * n if jacobian else 0):
            b, h = 1 + p + i, STATE_STEP[i // n]
            x0[i if i < n else N + i - n, b] += h
            steps.append(h)
        varied = {f.key for f in self.free} if jacobian else set()  # the kernel adds only what varies
        population = ArmPopulation(
            model,
            B,
            stiffness_scale=k_scale,
            damping_scale=d_scale,
            payload_mass=payload if "payload_mass" in varied else None,
            hub_inertia=hub if "hub_inertia" in varied else None,
        )
        C = np.zeros((len(self.names), 2 * N))
        C[np.arange(n), np.arange(n)] = 1.0
        C[n + np.arange(n), N + np.arange(n)] = 1.0
        if self.rec.strain is not None:
            C[2 * n :, :N] = model.kinematics.strain_matrix(list(self.rec.gauges))
        self.rollouts += B
        return population.rollout(x0, self.tau, self.dt, C), steps

    def residual_of(self, y: FloatArray) -> FloatArray:
        r = np.where(self.mask, (y - np.nan_to_num(self.measured)) / self.noise, 0.0)
        return np.asarray(r.ravel())

    def residual(self, x: FloatArray) -> FloatArray:
        try:
            out, _ = self.simulate(x, False)
        except np.linalg.LinAlgError:
            return np.full(self.measured.size, 1e6)  # an iterate where M(q) is lost: rejected
        r = self.residual_of(out[:, :, 0])
        return r if np.all(np.isfinite(r)) else np.full(self.measured.size, 1e6)

    def jacobian(self, x: FloatArray) -> FloatArray:
        out, steps = self.simulate(x, True)
        y0 = out[:, :, 0]
        J = np.empty((y0.size, len(steps)))
        for j, h in enumerate(steps):
            J[:, j] = (np.where(self.mask, out[:, :, 1 + j] - y0, 0.0) / self.noise).ravel() / h
        return J


def _check_identifiable(J: FloatArray, names: list[str]) -> float:
    """The scaled Jacobian's condition number; refuses a near-singular one, naming the
    parameters of its near-null direction."""
    norms = np.linalg.norm(J, axis=0)
    dead = [names[j] for j in np.flatnonzero(norms == 0.0)]
    if dead:
        raise UnidentifiableError(
            f"{', '.join(dead)}: not identifiable from this recording (the outputs do not depend on "
            f"{'it' if len(dead) == 1 else 'them'}: was the arm excited?)",
            dead,
        )
    _, s, vt = np.linalg.svd(J / norms, full_matrices=False)
    condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if condition > MAX_CONDITION:
        v = np.abs(vt[-1])
        mixed = [names[j] for j in np.flatnonzero(v > 0.2 * v.max())]
        raise UnidentifiableError(
            f"{', '.join(mixed)}: cannot be told apart from this recording (the Jacobian's condition "
            f"number is {condition:.3g}, above {MAX_CONDITION:.0g}): free fewer of them, or excite more",
            mixed,
        )
    return condition


def identify(
    recording: Recording,
    start: RobotParams,
    free: Sequence[str],
    *,
    noise: FloatArray | None = None,
    max_evaluations: int = 40,
) -> Identification:
    """Fit the ``free`` parameters of the arm ``start`` to ``recording`` (module docstring).

    Args:
        recording: the measurements and the applied torques.
        start: the arm the fit starts from (its other parameters are kept).
        free: e.g. ``["link_flexural_rigidity", "hub_inertia[0]"]``.
        noise: each channel's noise σ ``(C,)`` (θ, θ̇, strain); default: estimated.
        max_evaluations: the most residual evaluations the optimiser may make.

    Raises:
        IdentificationError: a bad request: an unknown or fixed key, an overlap, a model
            that is not physical, or a recording that does not fit the arm.
        UnidentifiableError: the free set cannot be told apart from this recording.
        NotConvergedError: no convergence in ``max_evaluations``.
    """
    began = time.monotonic()
    if not start.physical:
        raise IdentificationError(
            f"{start.name}: a published constant-inertia model has no physical parameters to fit"
        )
    if not free:
        raise IdentificationError("free: name one parameter at least")
    parsed = [FreeParameter.parse(text, start) for text in free]
    for i, a in enumerate(parsed):
        for b in parsed[:i]:
            if a.overlaps(b):
                raise IdentificationError(f"{a.name} and {b.name}: free a parameter once")
    if recording.n_joints != start.n_links:
        raise IdentificationError(f"the recording has {recording.n_joints} joints, the arm {start.n_links}")
    for link, x in recording.gauges:
        if not (0 <= link < start.n_links and 0.0 <= x <= start.links[link].length):
            raise IdentificationError(f"gauge at link {link}, x = {x} m: not on the arm")
    problem = _Problem(recording, start, parsed, noise)
    n, p = recording.n_joints, len(parsed)
    x0 = problem.x0()
    names = (
        [f.name for f in parsed]
        + [f"theta{i + 1}(0)" for i in range(n)]
        + [f"theta_dot{i + 1}(0)" for i in range(n)]
    )
    J0 = problem.jacobian(x0)
    condition = _check_identifiable(J0[:, :p] if p else J0, names[:p])
    r_start = problem.residual(x0)
    lo = np.concatenate(
        [[FREE_KEYS[f.key][2][0] / max(f.start(start)) for f in parsed], np.full(2 * n, -np.inf)]
    )
    hi = np.concatenate(
        [[FREE_KEYS[f.key][2][1] / min(f.start(start)) for f in parsed], np.full(2 * n, np.inf)]
    )
    scale = np.concatenate([np.full(p, 0.1), np.full(n, 1e-3), np.full(n, 1e-2)])
    result = scipy.optimize.least_squares(
        problem.residual,
        x0,
        jac=problem.jacobian,
        bounds=(lo, hi),
        x_scale=scale,
        method="trf",
        max_nfev=max_evaluations,
    )
    reached = {f.name: float(v) for f, v in zip(parsed, result.x[:p], strict=True)}
    if result.status <= 0:
        shown = ", ".join(f"{k} ×{v:.4g}" for k, v in reached.items())
        raise NotConvergedError(
            f"the fit did not converge in {result.nfev} evaluations (cost {result.cost:.4g}, from "
            f"{0.5 * float(r_start @ r_start):.4g}; reached {shown})",
            reached,
        )
    J, r = np.asarray(result.jac), np.asarray(result.fun)
    s2 = float(r @ r) / max(int(problem.mask.sum()) - x0.size, 1)
    cov = np.linalg.pinv(J.T @ J) * s2
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov[:p, :p] / np.outer(se[:p], se[:p]) if p else np.zeros((0, 0))
    fitted = with_free(start, parsed, result.x[:p])
    estimates = tuple(
        Estimate(
            name=f.name,
            units=f.units,
            start=f.start(start),
            value=f.start(fitted),
            standard_error=tuple(v * float(se[j]) for v in f.start(start)),
            factor=float(result.x[j]),
            factor_se=float(se[j]),
        )
        for j, f in enumerate(parsed)
    )
    out, _ = problem.simulate(result.x, False)
    simulated = out[:, :, 0]
    return Identification(
        params=fitted,
        estimates=estimates,
        correlation=corr,
        initial_theta=result.x[p : p + n].copy(),
        initial_theta_dot=result.x[p + n :].copy(),
        channels=problem.names,
        noise=problem.noise,
        rms_start=_rms(problem, r_start),
        rms=_rms(problem, r),
        simulated=simulated,
        measured=problem.measured,
        t=np.asarray(recording.t, dtype=float),
        condition=condition,
        rollouts=problem.rollouts,
        evaluations=int(result.nfev),
        jacobians=int(result.njev or 0) + 1,
        wall_s=time.monotonic() - began,
        message=str(result.message),
    )


def _rms(problem: _Problem, r: FloatArray) -> FloatArray:
    """Per channel, the RMS of the output error in the channel's units."""
    w = r.reshape(problem.measured.shape)
    count = np.maximum(problem.mask.sum(axis=0), 1)
    return np.asarray(np.sqrt((w**2).sum(axis=0) / count) * problem.noise)


def validate(recording: Recording, params: RobotParams, *, noise: FloatArray | None = None) -> Validation:
    """The output error of the arm ``params`` on ``recording``, its initial joint state
    fitted (nothing else): how well a fitted model predicts a run it has not seen."""
    problem = _Problem(recording, params, (), noise)
    result = scipy.optimize.least_squares(
        problem.residual, problem.x0(), jac=problem.jacobian, method="trf", max_nfev=20
    )
    out, _ = problem.simulate(result.x, False)
    return Validation(
        channels=problem.names,
        rms=_rms(problem, problem.residual(result.x)),
        noise=problem.noise,
        simulated=out[:, :, 0],
        measured=problem.measured,
        t=np.asarray(recording.t, dtype=float),
    )


def estimates_table(
    result: Identification, truth: Mapping[str, Sequence[float]] | None = None
) -> list[dict[str, Any]]:
    """One row per estimate (and entry): name, units, start, value, standard error, and,
    given ``truth`` (name → entries), the truth and the relative error."""
    rows = []
    for e in result.estimates:
        for i, (s, v, se) in enumerate(zip(e.start, e.value, e.standard_error, strict=True)):
            name = e.name if len(e.start) == 1 else f"{e.name}[{i}]"
            row: dict[str, Any] = {
                "name": name,
                "units": e.units,
                "start": s,
                "value": v,
                "standard_error": se,
            }
            if truth is not None and e.name in truth:
                row["truth"] = float(truth[e.name][i])
                row["error"] = (v - row["truth"]) / row["truth"]
            rows.append(row)
    return rows
