"""Monte Carlo robustness on the batched core: one controller, many sampled arms (pure).

``scripts/montecarlo.py`` is the command line over this module; its docstring says what
is sampled and what is measured. The loop is the lockstep suite's: at t_k the law sees
the true state (the energy law: θ, θ̇ and the base strain w″), its torque is saturated at
``max_effort`` and held over the RK4 step to t_k+1; the disturbance is continuous in t.
The experiment's simulator settings are read with the simulator node's own table
(:data:`flexlink_sim.node.spec.PARAMETERS`: the same defaults and checks), its gains
with the controller's (:mod:`flexlink_control.node.spec`), and an arm leaves the
run as the simulator's state does (:func:`flexlink_sim.simulation.simulator.diverged`).
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexlink_control.laws import plugins
from flexlink_control.laws.energy import EnergyController
from flexlink_control.laws.sliding_mode import sliding_mode_torque
from flexlink_control.node.spec import make_gains
from flexlink_control.studies import metrics
from flexlink_control.suite.experiment import Experiment, load_experiment
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import ParameterError, ParamTable
from flexlink_sim.model.dynamics import ArmModel, AssumedModesModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PresetError, load_preset
from flexlink_sim.model.validity import deflection_figures
from flexlink_sim.node import spec as simulator_spec
from flexlink_sim.simulation.population import ArmPopulation, SineDisturbance
from flexlink_sim.simulation.simulator import diverged

__all__ = [
    "CONTROLLERS",
    "MonteCarloError",
    "Sample",
    "Setup",
    "arm_metrics",
    "controller_values",
    "join",
    "run_arms",
    "sample",
    "setup",
    "simulate",
    "split",
    "summary",
]

CONTROLLERS = ("energy", "sliding_mode")
#: the simulator settings the batched core models (others are refused)
SIMULATOR_KEYS = (
    "initial_positions",
    "initial_modes",
    "initial_velocities",
    "disturbance_amplitude",
    "disturbance_frequency",
    "disturbance_phase",
    "max_effort",
    "integration_substeps",
)
_BOUNDS = ("max_abs_coordinate", "max_abs_rate")
LAST_WINDOW_S = 5.0
PERCENTILES = (5, 50, 95)


def controller_values(name: str, given: Mapping[str, Any], n: int) -> dict[str, Any]:
    """The law's gains from an experiment's controller entry, validated by its table (every
    gain must be given: the Monte Carlo question is about those gains)."""
    table = ParamTable(name, plugins.get(name).parameters)
    missing = [p.name for p in table if p.dynamic and p.name not in given]
    if missing:
        raise MonteCarloError(f"experiment.controller.{missing[0]}: missing (give every gain)")
    try:
        return table.validate({p.name: given[p.name] for p in table if p.name in given}, {"n": n})
    except ParameterError as exc:
        raise MonteCarloError(f"experiment.controller: {exc}") from exc


class MonteCarloError(ConfigurationError):
    """The experiment or the options ask for something the batched core cannot run."""


@dataclass(frozen=True)
class Setup:
    experiment: Experiment
    model: ArmModel
    dt: float
    substeps: int
    x0: np.ndarray
    max_effort: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    max_abs_coordinate: float
    max_abs_rate: float


def setup(path: Path) -> Setup:
    """Load and check an experiment for the batched core."""
    exp = load_experiment(path)
    name = exp.controller["name"]
    if name not in CONTROLLERS:
        raise MonteCarloError(
            f"{path}: controller {name!r} is not batched; montecarlo.py runs {', '.join(CONTROLLERS)}"
        )
    if exp.contact:
        raise MonteCarloError(f"{path}: experiment.contact: the contact model is not batched")
    if name != "energy" and exp.controller.get("state_source", exp.state_source) != "truth":
        raise MonteCarloError(f"{path}: state_source: the Kalman filter is not batched; use truth")
    if exp.standby:
        raise MonteCarloError(f"{path}: experiment.standby: one controller per Monte Carlo run")
    unknown = sorted(set(exp.simulator) - set(SIMULATOR_KEYS))
    if unknown:
        raise MonteCarloError(
            f"{path}: experiment.simulator.{unknown[0]}: not modelled by the batched core "
            f"(it takes {', '.join(sorted(SIMULATOR_KEYS))})"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        try:
            model = build_model(load_preset(exp.preset))
        except PresetError as exc:
            raise MonteCarloError(f"{path}: experiment.preset: {exc}") from exc
    n = model.n_links
    try:
        controller_values(name, exp.controller, n)
    except MonteCarloError as exc:
        raise MonteCarloError(f"{path}: {exc}") from None
    if len(exp.setpoint) != n:
        raise MonteCarloError(f"{path}: experiment.setpoint: expected {n} angles, got {exp.setpoint}")
    table = simulator_spec.PARAMETERS.select(*SIMULATOR_KEYS, *_BOUNDS)
    try:  # the simulator node's own table: the same defaults and checks
        v = table.validate(exp.simulator, simulator_spec.sizes(model))
    except ParameterError as exc:
        raise MonteCarloError(f"{path}: experiment.simulator: {exc}") from exc
    N = model.n_coordinates
    return Setup(
        experiment=exp,
        model=model,
        dt=1.0 / exp.rate_hz,
        substeps=v["integration_substeps"],
        x0=np.concatenate(
            [v["initial_positions"], v["initial_modes"], v["initial_velocities"], np.zeros(N - n)]
        ),
        max_effort=np.array(v["max_effort"]),
        amplitude=np.array(v["disturbance_amplitude"]),
        frequency=np.array(v["disturbance_frequency"]),
        phase=np.array(v["disturbance_phase"]),
        max_abs_coordinate=v["max_abs_coordinate"],
        max_abs_rate=v["max_abs_rate"],
    )


@dataclass(frozen=True)
class Sample:
    """Per-arm parameters: scales ``(n, B)``, payload ``(B,)`` (None: not varied), disturbance."""

    stiffness_scale: np.ndarray
    damping_scale: np.ndarray
    payload_mass: np.ndarray | None
    disturbance: SineDisturbance


def sample(s: Setup, arms: int, spread: float, seed: int) -> Sample:
    """Arm 0 nominal; the others uniform within ±spread (see the module docstring)."""
    rng = np.random.default_rng(seed)
    n = s.model.n_links

    def scale(shape: tuple[int, ...]) -> np.ndarray:
        out = rng.uniform(1.0 - spread, 1.0 + spread, shape)
        out[..., 0] = 1.0
        return out

    k, d = scale((n, arms)), scale((n, arms))
    payload = None
    if isinstance(s.model, AssumedModesModel):
        payload = s.model.params.payload_mass * scale((arms,))
    amplitude = s.amplitude[:, None] * scale((n, arms))
    phase = np.where(np.arange(arms) == 0, s.phase[:, None], rng.uniform(0.0, 2 * np.pi, (n, arms)))
    frequency = np.repeat(s.frequency[:, None], arms, axis=1)
    return Sample(k, d, payload, SineDisturbance(amplitude, frequency, phase))


def simulate(
    s: Setup, p: Sample, duration: float, record_every: int, chunk: int = 256, progress: bool = False
) -> dict[str, np.ndarray]:
    """Run every arm; returns the recorded time series and per-arm accumulators."""
    model, exp = s.model, s.experiment
    n, N = model.n_links, model.n_coordinates
    B = p.stiffness_scale.shape[1]
    pop = ArmPopulation(model, B, p.stiffness_scale, p.damping_scale, p.payload_mass, chunk=chunk)
    theta_d = np.asarray(exp.setpoint, dtype=float)
    zero = np.zeros(n)
    c = exp.controller
    gains = make_gains(c["name"], controller_values(c["name"], c, n))
    if c["name"] == "energy":
        energy = EnergyController(gains)
        strain_matrix = model.kinematics.strain_matrix()
    steps = round(duration / s.dt)
    x = np.repeat(s.x0[:, None], B, axis=1)
    alive = np.ones(B, dtype=bool)
    diverged_at = np.full(B, np.nan)
    peak = np.zeros((n, B))
    energy_integral = np.zeros((n, B))
    kept = range(0, steps + 1, record_every)
    record_t = np.array([k * s.dt for k in kept])
    record_q = np.full((len(kept), N, B), np.nan)
    h = s.dt / s.substeps
    started = time.monotonic()
    for k in range(steps + 1):
        t = k * s.dt
        if k % record_every == 0:
            record_q[k // record_every] = np.where(alive, x[:N], np.nan)
        if k == steps:
            break
        q, qd = x[:N], x[N:]
        if c["name"] == "energy":
            tau = energy.torque(t, q[:n].T, qd[:n].T, (strain_matrix @ q).T, theta_d).T
        else:
            tau = sliding_mode_torque(model, q, qd, theta_d, zero, zero, gains).tau
        tau = np.clip(tau, -s.max_effort[:, None], s.max_effort[:, None])
        tau[:, ~alive] = 0.0
        peak = np.maximum(peak, np.abs(tau))
        energy_integral += tau**2 * s.dt
        for sub in range(s.substeps):
            x = pop.step(t + sub * h, x, tau, h, p.disturbance)
        bad = diverged(x, model.index, s.max_abs_coordinate, s.max_abs_rate)
        newly = bad & alive
        if newly.any():
            diverged_at[newly] = t + s.dt
            alive &= ~bad
            x[:, newly] = np.repeat(s.x0[:, None], newly.sum(), axis=1)  # parked; never recorded again
        if progress and k % max(1, steps // 10) == 0 and k:
            rate = k * B / (time.monotonic() - started)
            print(f"montecarlo: t = {t:.2f} s of {duration:g} s, {rate:,.0f} arm-steps/s", flush=True)
    return {
        "t": record_t,
        "q": record_q,
        "peak_torque": peak,
        "control_energy": energy_integral,
        "diverged_at": diverged_at,
        "wall_s": np.array(time.monotonic() - started),
        "arm_steps": np.array(steps * B),
    }


def arm_metrics(s: Setup, run: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every metric of every arm, arrays ``(…, B)``; NaN where an arm diverged or never settled."""
    model = s.model
    n = model.n_links
    t, q = run["t"], run["q"]
    B = q.shape[2]
    theta = q[:, :n, :]  # (T, n, B)
    target = np.asarray(s.experiment.setpoint, dtype=float)
    e = theta - target[None, :, None]
    last = metrics.window(t, LAST_WINDOW_S)
    first_modes = [vs.start for vs in model.kinematics.v_slices]
    settle = metrics.settling_time(
        t, theta.reshape(len(t), n * B), np.repeat(target, B), theta[0].reshape(n * B)
    )
    settling = np.array([np.nan if v is None else v for v in settle]).reshape(n, B)
    slopes, ratios = deflection_figures(model.kinematics, np.moveaxis(q, 2, 1))  # (T, B, n) each
    diverged = np.isfinite(run["diverged_at"])
    out = {
        "final_error_rad": np.abs(e[-1]),
        "error_rms_last_5s_rad": metrics.rms(e[last].reshape(int(last.sum()), n * B)).reshape(n, B),
        "settling_time_s": settling,
        "vibration_rms_last_5s_m": metrics.rms(
            q[last][:, first_modes, :].reshape(int(last.sum()), -1)
        ).reshape(len(first_modes), B),
        "peak_torque_Nm": run["peak_torque"],
        "control_energy_N2m2s": run["control_energy"],
        "max_tip_slope_rad": np.nanmax(slopes, axis=0).T
        if isinstance(model, AssumedModesModel)
        else np.full((n, B), np.nan),
        "max_deflection_ratio": np.nanmax(ratios, axis=0).T
        if isinstance(model, AssumedModesModel)
        else np.full((n, B), np.nan),
    }
    for key in out:
        out[key] = np.where(diverged[None, :], np.nan, out[key])
    return out


def split(p: Sample, size: int) -> list[tuple[int, Sample]]:
    """``p`` in consecutive blocks of ``size`` arms (the last may be smaller), each with the
    index of its first arm: the independent jobs of a study."""
    B = p.stiffness_scale.shape[1]

    def part(a: slice) -> Sample:
        d = p.disturbance
        return Sample(
            p.stiffness_scale[:, a].copy(),
            p.damping_scale[:, a].copy(),
            None if p.payload_mass is None else p.payload_mass[a].copy(),
            SineDisturbance(d.amplitude[:, a].copy(), d.frequency[:, a].copy(), d.phase[:, a].copy()),
        )

    return [(a, part(slice(a, min(a + size, B)))) for a in range(0, B, size)]


@functools.lru_cache(maxsize=4)
def _setup(path: str) -> Setup:
    """One worker builds a run's model once, however many blocks of arms it runs."""
    return setup(Path(path))


def run_arms(path: Path, p: Sample, duration: float, record_every: int) -> dict[str, Any]:
    """One block of arms (a job): simulated, then measured; only the per-arm numbers are
    returned (``values`` as :func:`arm_metrics`, ``diverged_at``, ``wall_s``, ``arm_steps``).
    The block is stepped as one chunk of the batched core."""
    s = _setup(str(path))
    run = simulate(s, p, duration, record_every, chunk=p.stiffness_scale.shape[1])
    return {
        "values": arm_metrics(s, run),
        "diverged_at": run["diverged_at"],
        "wall_s": float(run["wall_s"]),
        "arm_steps": int(run["arm_steps"]),
    }


def join(parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The blocks' results of :func:`run_arms`, in arm order, as one."""
    keys = parts[0]["values"].keys()
    return {
        "values": {k: np.concatenate([part["values"][k] for part in parts], axis=-1) for k in keys},
        "diverged_at": np.concatenate([part["diverged_at"] for part in parts]),
        "wall_s": sum(part["wall_s"] for part in parts),
        "arm_steps": sum(part["arm_steps"] for part in parts),
    }


def summary(values: np.ndarray) -> dict[str, Any]:
    """Percentiles over the arms of each row (NaN arms left out), JSON-ready."""
    rows = []
    for row in np.atleast_2d(values):
        finite = row[np.isfinite(row)]
        entry: dict[str, Any] = {
            "arms": int(finite.size),
            "nominal": None if not np.isfinite(row[0]) else float(row[0]),
        }
        for p in PERCENTILES:
            entry[f"p{p}"] = float(np.percentile(finite, p)) if finite.size else None
        entry["max"] = float(finite.max()) if finite.size else None
        rows.append(entry)
    return {"per_joint_or_link": rows}
