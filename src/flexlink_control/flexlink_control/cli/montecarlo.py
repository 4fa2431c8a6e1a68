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
  ``flexlink_sim.simulation.population``),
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

The arms run in blocks of ``--chunk`` arms, each an independent job on dask.distributed
(flexlink_control.studies.dispatch): a LocalCluster of one worker per CPU by default,
``--scheduler ADDRESS`` for an existing cluster (its workers need this repository and the
experiment at the same paths), ``--serial`` for none. The blocks are the same either way,
and so are the results, to the bit. A block that fails (or whose worker dies) is run once
more; if it fails again nothing is written and the exit status is 1.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from flexlink_control.studies.dispatch import Job, add_backend_arguments, run_for_command_line
from flexlink_control.studies.montecarlo import join, run_arms, sample, setup, split, summary
from flexlink_control.studies.montecarlo_report import histograms, json_array, markdown
from flexlink_msgs_py.errors import EXIT_CONFIG, EXIT_FAILED, ConfigurationError
from flexlink_sim.model.validity import ValidityBound

ROOT = Path()  # experiments/ and report/ are the working directory's (the repository's)
DEFAULT_EXPERIMENT = ROOT / "experiments" / "deluca_energy_disturbed.yaml"


def run(args: argparse.Namespace) -> int:
    path = args.experiment.resolve()
    s = setup(path)
    duration = args.duration if args.duration is not None else s.experiment.duration
    p = sample(s, args.arms, args.spread, args.seed)
    blocks = split(p, args.chunk)
    jobs = []
    for a, part in blocks:
        size = part.stiffness_scale.shape[1]
        jobs.append(
            Job(f"arms {a}-{a + size - 1}", run_arms, (path, part, duration, args.record_every), size)
        )
    started = time.monotonic()
    outcomes, where = run_for_command_line(
        "montecarlo",
        args,
        jobs,
        lambda where: (
            f"{s.experiment.name}: {args.arms} arms, ±{100 * args.spread:g} %, {duration:g} s, "
            f"{len(jobs)} blocks of ≤ {args.chunk} arms {where}"
        ),
    )
    wall = time.monotonic() - started
    failed = [o for o in outcomes if not o.ok]
    if failed:  # the summary of a sample with holes would not be the sample's
        print(f"montecarlo: {len(failed)} of {len(jobs)} blocks failed; nothing written", file=sys.stderr)
        return EXIT_FAILED
    out = join([o.value for o in outcomes])
    values = out["values"]
    diverged = int(np.isfinite(out["diverged_at"]).sum())
    bound = ValidityBound()
    worst_slope = np.nanmax(
        np.where(np.isfinite(values["max_tip_slope_rad"]), values["max_tip_slope_rad"], -1.0), axis=0
    )
    worst_ratio = np.nanmax(
        np.where(np.isfinite(values["max_deflection_ratio"]), values["max_deflection_ratio"], -1.0), axis=0
    )
    left = int(np.sum((worst_slope > bound.max_tip_slope) | (worst_ratio > bound.max_deflection_ratio)))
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
        "wall_s": wall,
        "compute_s": float(out["wall_s"]),
        "ran": where,
        "arm_steps_per_s": float(out["arm_steps"]) / max(wall, 1e-9),
        "summary": {key: summary(v) for key, v in values.items()},
        "arms_detail": {
            "stiffness_scale": p.stiffness_scale.tolist(),
            "damping_scale": p.damping_scale.tolist(),
            "payload_mass_kg": None if p.payload_mass is None else p.payload_mass.tolist(),
            "disturbance_amplitude_Nm": p.disturbance.amplitude.tolist(),
            "disturbance_phase_rad": p.disturbance.phase.tolist(),
            "diverged_at_s": [None if not np.isfinite(v) else float(v) for v in out["diverged_at"]],
            **{key: json_array(v) for key, v in values.items()},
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
    parser.add_argument(
        "--chunk",
        type=int,
        default=256,
        help="arms stepped together in one block, one job each (default 256)",
    )
    add_backend_arguments(parser)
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
            return EXIT_CONFIG
    try:
        return run(args)
    except ConfigurationError as exc:
        print(f"montecarlo: {exc}", file=sys.stderr)
        return EXIT_CONFIG


if __name__ == "__main__":
    sys.exit(main())
