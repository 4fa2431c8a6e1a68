#!/usr/bin/env python3
"""Monte Carlo robustness study on the batched core: one controller, many sampled arms.

    .venv/bin/python scripts/montecarlo.py [EXPERIMENT] [--arms 500] [--spread 0.2]
        [--duration S] [--seed 0] [--out report/montecarlo] [--svg]

EXPERIMENT (default ``experiments/deluca_energy_disturbed.yaml``) gives the preset, the
controller and its gains, the set-point, the initial state and the disturbance, as for
``launch.py``. Arm 0 is that experiment exactly. Every other arm samples, independently
and uniformly within ±spread of nominal:

- each link's flexural rigidity EI and modal damping ratio ζ,
- the payload mass (assumed-modes presets; the mode shapes stay the nominal ones, see
  ``flexlink_sim.population``),
- each joint's disturbance amplitude, with a uniform random phase.

The controller keeps the nominal model and gains: that is the robustness question. The
loop is the lockstep suite's: at t_k the law sees the true state (the energy law: θ, θ̇
and the base strain w″), its torque is saturated at ``max_effort`` and held over the RK4
step to t_k+1; the disturbance is continuous in t. An arm whose state leaves the
simulator's bounds (not finite, |v| > 1e3, |q̇| > 1e4) is stopped and counted as
diverged. Runs with an estimator or a contact surface are refused: the Kalman filter and
the contact model are not batched.

Writes ``<out>/montecarlo.json`` (every arm's parameters and metrics, and percentiles),
``<out>/montecarlo.md`` and ``<out>/histograms.png``. The metrics are the report's
(scripts/report.py): final joint error, its RMS over the last 5 s, 2 % settling time,
the RMS of each link's first mode over the last 5 s, peak torque, ∫τ² dt, and the
largest link-tip slope. Samples for the windowed metrics are kept every ``--record-every``
steps (10 ms by default); peaks, ∫τ² and final values use every step.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from flexlink_control import metrics  # noqa: E402
from flexlink_control.energy import EnergyController, EnergyGains  # noqa: E402
from flexlink_control.sliding_mode import SlidingModeGains, sliding_mode_torque  # noqa: E402
from flexlink_sim.kinematics import MAX_TIP_SLOPE  # noqa: E402
from flexlink_sim.model import ArmModel, AssumedModesModel, NonPhysicalModelWarning, build_model  # noqa: E402
from flexlink_sim.params import PresetError, load_preset  # noqa: E402
from flexlink_sim.population import ArmPopulation, SineDisturbance  # noqa: E402
from launch import Experiment, ExperimentError, load_experiment  # noqa: E402

EXIT_FAILED, EXIT_USAGE = 1, 2
DEFAULT_EXPERIMENT = ROOT / "experiments" / "deluca_energy_disturbed.yaml"
CONTROLLERS = ("energy", "sliding_mode")
SIMULATOR_KEYS = {
    "initial_positions",
    "initial_modes",
    "initial_velocities",
    "disturbance_amplitude",
    "disturbance_frequency",
    "disturbance_phase",
    "max_effort",
    "integration_substeps",
}
GAINS = {"energy": ("kp", "kd", "ki"), "sliding_mode": ("lam", "eta", "delta_f", "boundary", "phi")}
#: the simulator node's divergence bounds (max_abs_coordinate, max_abs_rate)
MAX_ABS_COORDINATE, MAX_ABS_RATE = 1e3, 1e4
LAST_WINDOW_S = 5.0
PERCENTILES = (5, 50, 95)


class MonteCarloError(ValueError):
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


def _vector(exp: Experiment, key: str, n: int, default: float) -> np.ndarray:
    value = exp.simulator.get(key, [default] * n)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MonteCarloError(f"{exp.source}: experiment.simulator.{key}: expected {n} numbers") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise MonteCarloError(
            f"{exp.source}: experiment.simulator.{key}: expected {n} finite numbers, got {value!r}"
        )
    return a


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
    unknown = sorted(set(exp.simulator) - SIMULATOR_KEYS)
    if unknown:
        raise MonteCarloError(
            f"{path}: experiment.simulator.{unknown[0]}: not modelled by the batched core "
            f"(it takes {', '.join(sorted(SIMULATOR_KEYS))})"
        )
    missing = [k for k in GAINS[name] if k not in exp.controller]
    if missing:
        raise MonteCarloError(f"{path}: experiment.controller.{missing[0]}: missing (give every gain)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        try:
            model = build_model(load_preset(exp.preset))
        except PresetError as exc:
            raise MonteCarloError(f"{path}: experiment.preset: {exc}") from exc
    n, N = model.n_links, model.n_coordinates
    if len(exp.setpoint) != n:
        raise MonteCarloError(f"{path}: experiment.setpoint: expected {n} angles, got {exp.setpoint}")
    x0 = np.concatenate(
        [
            _vector(exp, "initial_positions", n, 0.0),
            _vector(exp, "initial_modes", N - n, 0.0),
            _vector(exp, "initial_velocities", n, 0.0),
            np.zeros(N - n),
        ]
    )
    substeps = exp.simulator.get("integration_substeps", 1)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise MonteCarloError(f"{path}: experiment.simulator.integration_substeps: expected an integer >= 1")
    return Setup(
        experiment=exp,
        model=model,
        dt=1.0 / exp.rate_hz,
        substeps=substeps,
        x0=x0,
        max_effort=_vector(exp, "max_effort", n, 100.0),
        amplitude=_vector(exp, "disturbance_amplitude", n, 0.0),
        frequency=_vector(exp, "disturbance_frequency", n, 0.0),
        phase=_vector(exp, "disturbance_phase", n, 0.0),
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
    s: Setup, p: Sample, duration: float, record_every: int, chunk: int = 512, progress: bool = False
) -> dict[str, np.ndarray]:
    """Run every arm; returns the recorded time series and per-arm accumulators."""
    model, exp = s.model, s.experiment
    n, N = model.n_links, model.n_coordinates
    B = p.stiffness_scale.shape[1]
    pop = ArmPopulation(model, B, p.stiffness_scale, p.damping_scale, p.payload_mass, chunk=chunk)
    theta_d = np.asarray(exp.setpoint, dtype=float)
    zero = np.zeros(n)
    c = exp.controller
    if c["name"] == "energy":
        energy = EnergyController(EnergyGains(np.array(c["kp"]), np.array(c["kd"]), np.array(c["ki"])))
        strain_matrix = model.kinematics.strain_matrix()
    else:
        gains = SlidingModeGains(
            np.array(c["lam"]),
            np.array(c["eta"]),
            np.array(c["delta_f"]),
            str(c["boundary"]),
            float(c["phi"]),
        )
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
        bad = ~np.all(np.isfinite(x), axis=0)
        with np.errstate(invalid="ignore"):
            bad |= np.max(np.abs(x[n:N]), axis=0, initial=0.0) > MAX_ABS_COORDINATE
            bad |= np.max(np.abs(x[N:]), axis=0) > MAX_ABS_RATE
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
    slopes = np.abs(model.kinematics.tip_slopes(np.moveaxis(q, 2, 1)))  # (T, B, n)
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
    }
    for key in out:
        out[key] = np.where(diverged[None, :], np.nan, out[key])
    return out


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


def histograms(values: dict[str, np.ndarray], path: Path, svg: bool, title: str) -> list[Path]:
    panels = [
        ("error_rms_last_5s_rad", "joint error RMS, last 5 s [rad]", "joint"),
        ("settling_time_s", "settling time (2 %) [s]", "joint"),
        ("vibration_rms_last_5s_m", "first-mode RMS, last 5 s [m]", "link"),
        ("control_energy_N2m2s", "control effort ∫τ² dt [N²·m²·s]", "joint"),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    for ax, (key, label, what) in zip(axes.ravel(), panels, strict=True):
        for i, row in enumerate(values[key]):
            finite = row[np.isfinite(row)]
            if finite.size:
                (line,) = ax.plot([], [])
                ax.hist(finite, bins=30, alpha=0.5, color=line.get_color(), label=f"{what} {i + 1}")
                if np.isfinite(row[0]):
                    ax.axvline(row[0], color=line.get_color(), linestyle="--", linewidth=1)
        ax.set_xlabel(label)
        ax.set_ylabel("arms")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, title="dashed: nominal arm", title_fontsize=7)
    fig.suptitle(title)
    written = [path]
    fig.savefig(path, dpi=110)
    if svg:
        fig.savefig(path.with_suffix(".svg"))
        written.append(path.with_suffix(".svg"))
    plt.close(fig)
    return written


def markdown(result: dict[str, Any]) -> str:
    exp = result["experiment"]
    lines = [
        f"# Monte Carlo: {exp['name']} ({result['arms']} arms, ±{100 * result['spread']:g} %)",
        "",
        f"{exp['description']}. Preset `{exp['preset']}`, controller `{exp['controller']}`, "
        f"{result['duration_s']:g} s at {exp['rate_hz']:g} Hz, seed {result['seed']}. "
        f"Arm 0 is the nominal experiment. Diverged: {result['diverged']} of {result['arms']}; "
        f"left the small-deflection model (tip slope > {MAX_TIP_SLOPE} rad): {result['left_model']}.",
        "",
        "| metric | joint/link | nominal | p5 | p50 | p95 | max | arms |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def fmt(v: float | None) -> str:
        return "—" if v is None else f"{v:.4g}"

    for key, s in result["summary"].items():
        for i, row in enumerate(s["per_joint_or_link"]):
            cells = [fmt(row["nominal"]), *(fmt(row[f"p{p}"]) for p in PERCENTILES), fmt(row["max"])]
            lines.append(f"| {key} | {i + 1} | " + " | ".join(cells) + f" | {row['arms']} |")
    lines += ["", "![histograms](histograms.png)", ""]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    s = setup(args.experiment)
    duration = args.duration if args.duration is not None else s.experiment.duration
    p = sample(s, args.arms, args.spread, args.seed)
    print(
        f"montecarlo: {s.experiment.name}: {args.arms} arms, ±{100 * args.spread:g} %, {duration:g} s",
        flush=True,
    )
    out = simulate(s, p, duration, args.record_every, chunk=args.chunk, progress=True)
    values = arm_metrics(s, out)
    diverged = int(np.isfinite(out["diverged_at"]).sum())
    slopes = values["max_tip_slope_rad"]
    left = int(np.sum(np.nanmax(np.where(np.isfinite(slopes), slopes, -1.0), axis=0) > MAX_TIP_SLOPE))
    exp = s.experiment
    result: dict[str, Any] = {
        "experiment": {
            "name": exp.name,
            "description": exp.description,
            "source": exp.source,
            "preset": exp.preset,
            "controller": exp.controller["name"],
            "rate_hz": exp.rate_hz,
            "setpoint_rad": exp.setpoint,
        },
        "arms": args.arms,
        "spread": args.spread,
        "seed": args.seed,
        "duration_s": duration,
        "diverged": diverged,
        "left_model": left,
        "wall_s": float(out["wall_s"]),
        "arm_steps_per_s": float(out["arm_steps"]) / max(float(out["wall_s"]), 1e-9),
        "summary": {key: summary(v) for key, v in values.items()},
        "arms_detail": {
            "stiffness_scale": p.stiffness_scale.tolist(),
            "damping_scale": p.damping_scale.tolist(),
            "payload_mass_kg": None if p.payload_mass is None else p.payload_mass.tolist(),
            "disturbance_amplitude_Nm": p.disturbance.amplitude.tolist(),
            "disturbance_phase_rad": p.disturbance.phase.tolist(),
            "diverged_at_s": [None if not np.isfinite(v) else float(v) for v in out["diverged_at"]],
            **{key: np.where(np.isfinite(v), v, None).tolist() for key, v in values.items()},
        },
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "montecarlo.json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    (args.out / "montecarlo.md").write_text(markdown(result), encoding="utf-8")
    title = f"{exp.name}: {args.arms} arms, ±{100 * args.spread:g} % (EI, ζ, payload, disturbance)"
    histograms(values, args.out / "histograms.png", args.svg, title)
    print(
        f"montecarlo: {diverged} of {args.arms} diverged; {result['arm_steps_per_s']:,.0f} arm-steps/s; "
        f"wrote {args.out / 'montecarlo.md'}",
        flush=True,
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("experiment", nargs="?", type=Path, default=DEFAULT_EXPERIMENT)
    parser.add_argument("--arms", type=int, default=500, help="number of arms, arm 0 nominal (default 500)")
    parser.add_argument("--spread", type=float, default=0.2, help="± fraction of nominal (default 0.2)")
    parser.add_argument("--duration", type=float, help="simulated time [s] (default: the experiment's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--record-every", type=int, default=10, help="steps between kept samples")
    parser.add_argument("--chunk", type=int, default=512, help="arms stepped together in one block")
    parser.add_argument("--out", type=Path, default=ROOT / "report" / "montecarlo")
    parser.add_argument("--svg", action="store_true", help="also write the figure as SVG")
    args = parser.parse_args(argv)
    problems = [
        f"--arms must be >= 1, got {args.arms}" if args.arms < 1 else "",
        f"--spread must be in [0, 1), got {args.spread}" if not 0.0 <= args.spread < 1.0 else "",
        f"--duration must be > 0, got {args.duration}"
        if args.duration is not None and not args.duration > 0
        else "",
        f"--record-every must be >= 1, got {args.record_every}" if args.record_every < 1 else "",
        f"--chunk must be >= 1, got {args.chunk}" if args.chunk < 1 else "",
        f"--seed must be >= 0, got {args.seed}" if args.seed < 0 else "",
    ]
    for problem in problems:
        if problem:
            print(f"montecarlo: {problem}", file=sys.stderr)
            return EXIT_USAGE
    try:
        return run(args)
    except (ExperimentError, MonteCarloError) as exc:
        print(f"montecarlo: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
