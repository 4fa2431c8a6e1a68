#!/usr/bin/env python3
"""The seed's inverse-dynamics experiments (§5.2.5.1, §5.3.4.1) on the pure model core.

Runs each experiment with full-state feedback, the control sampled at 1 kHz and held
(zero-order hold) over each RK4 step, the 0.3 cos t joint disturbance where the seed
uses it, and writes ``report/study/metrics.{json,md}`` and one figure per run. The book
runs use the seed's step set-point; on deluca a step makes the links bend beyond the
small-deflection model within 0.5 s, so the deluca runs also track a 10 s quintic (five
periods of its 0.48 Hz mode) to the same set-point. A physical run whose link-tip slope
exceeds LOST_TIP_SLOPE (0.5 rad) is stopped and reported as diverged; the metrics say
when a run left the validity bound (flexlink_sim.model.validity, 0.15 rad and w/L 0.1).

Findings this reproduces (README, "What the study shows"): inverse dynamics makes each
joint behave like the Schur complement S = M11 − M12 M22⁻¹ M21, and deluca's S22 is
2.3e-4 kg·m² against 0.134 kg·m² rigid, so (i) a joint torque disturbance is amplified
~4300× (the 0.3 cos t run leaves the model within 0.03 s), and (ii) with the torque held
over 1 ms the law cancels the structural damping: residual vibration no longer decays.

This is the model-level study. The ROS node suite (simulator, estimator, controllers,
recorder) reproduces it through DDS once those nodes exist.

    .venv/bin/python scripts/model_study.py [--out report/study] [--duration 30]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from flexlink_control.studies.model_study import CASES, metrics, run
from flexlink_control.studies.model_study_report import markdown, plot
from flexlink_sim.model.dynamics import NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import load_preset


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("report/study"), help="output directory")
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run (> 5)")
    args = parser.parse_args(argv)
    if not (np.isfinite(args.duration) and args.duration > 5.0):
        parser.error("--duration must be a number > 5 (the metrics use the last 5 s)")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    start = time.perf_counter()
    for i, exp in enumerate(CASES, 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)  # the book's M, documented
            model = build_model(load_preset(exp.preset))
        t0 = time.perf_counter()
        print(f"[{i}/{len(CASES)}] {exp.name}, {exp.preset}, {args.duration:g} s simulated", flush=True)
        result = run(exp, model, args.duration)
        wall = time.perf_counter() - t0
        row = metrics(exp, model, result)
        row["figure"] = str(plot(exp, model, result, args.out))
        row["wall_time_s"] = round(wall, 2)
        rows.append(row)
        if row["diverged_at_s"] is not None:
            outcome = f"diverged at t = {row['diverged_at_s']:.2f} s"
        else:
            final = np.round(np.asarray(row["final_joint_error_rad"], dtype=float), 5).tolist()
            outcome = f"final error {final} rad"
        print(f"      {float(result.t[-1]) / wall:.1f}× real time, {outcome}", flush=True)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    (args.out / "metrics.md").write_text(markdown(rows))
    print(markdown(rows))
    print(
        f"wrote {args.out}/metrics.md, metrics.json and {len(rows)} figures "
        f"in {time.perf_counter() - start:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
