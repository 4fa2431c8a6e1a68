#!/usr/bin/env python3
"""The comparison study: run experiments through the node suite in lockstep, record each,
and write one report comparing them.

    .venv/bin/python scripts/compare.py                      # the study below → report/index.md
    .venv/bin/python scripts/compare.py experiments/deluca_energy.yaml experiments/deluca_force.yaml

Each experiment runs through ``scripts/launch.py --lockstep`` (simulator, estimator when
the controller needs it, controller, recorder), in one process unless ``--processes``,
into ``<out>/bags/<name>``; its log goes to ``<out>/logs/<name>.log``. Progress (which
run, simulated time, speed) is printed as it goes. Then ``scripts/report.py`` turns the
bags into ``<out>/index.md``, ``metrics.json`` and the figures. A run that fails is
reported and the others still run; the exit status is then 1.

The default study is the seed's §5.2.5 and §5.3.4 runs on ``book``, and the four
controllers and two baselines (joint PD, LQR on the Kalman estimate) on ``deluca`` under
the same 0.01 cos t joint disturbance (STUDY).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from flexlink_control.experiment import load_experiment
from flexlink_control.report import outcome, report
from flexlink_msgs_py import progress
from flexlink_msgs_py.errors import EXIT_CONFIG, ConfigurationError, FlexlinkError

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXIT_FAILED = 1

STUDY = [
    "seed_5_2_5_1_inverse_dynamics",
    "seed_5_2_5_1_inverse_dynamics_disturbed",
    "seed_5_2_5_2_energy",
    "seed_5_3_4_1_inverse_dynamics_kf",
    "seed_5_3_4_2_sliding_mode",
    "deluca_inverse_dynamics_disturbed",
    "deluca_energy_disturbed",
    "deluca_sliding_mode",
    "deluca_force_disturbed",
    # the baselines (plugins): the rigid-arm PD and LQR on the Kalman estimate
    "deluca_joint_pd_disturbed",
    "deluca_lqr_kf_disturbed",
]


def experiment_name(path: Path) -> tuple[str, float]:
    """Name and duration of an experiment file (validated: a bad one is refused up front)."""
    exp = load_experiment(path)
    return exp.name, exp.duration


def _clear_bag(bag: Path) -> None:
    """Remove a bag of an earlier study run; refuse to remove anything else."""
    if not bag.exists():
        return
    if not bag.is_dir() or (any(bag.iterdir()) and not (bag / "metadata.yaml").exists()):
        raise ConfigurationError(f"{bag} exists and is not a bag; move it away")
    shutil.rmtree(bag)


def run_one(
    index: int,
    total: int,
    path: Path,
    bag: Path,
    log: Path,
    duration: float,
    processes: bool,
    domain_id: int | None,
) -> bool:
    """One experiment through launch.py; True if it completed."""
    name, _ = experiment_name(path)
    cmd = [
        sys.executable,
        str(HERE / "launch.py"),
        str(path),
        "--lockstep",
        "--bag",
        str(bag),
        "--progress-json",
    ]
    cmd += ["--duration", f"{duration:g}"]
    if not processes:
        cmd.append("--in-process")
    if domain_id is not None:
        cmd += ["--domain-id", str(domain_id)]
    tty = sys.stdout.isatty()
    start = time.monotonic()
    last_print = 0.0
    with log.open("w", encoding="utf-8") as out:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ)
        )
        assert proc.stdout is not None
        for line in proc.stdout:
            out.write(line)
            records = progress.parse_lines(line, progress.PROGRESS)
            now = time.monotonic()
            if records and (tty or now - last_print >= 10.0):
                last_print = now
                record = records[-1]
                text = (
                    f"[{index}/{total}] {name}: t = {record['sim_time_s']:.1f} / {duration:g} s "
                    f"({record['real_time_factor']:.2f}× real time)"
                )
                print("\r" + text.ljust(78) if tty else text, end="" if tty else "\n", flush=True)
        rc = proc.wait()
    wall = time.monotonic() - start
    if tty:
        print("\r" + " " * 78 + "\r", end="")
    if rc == 0:
        print(f"[{index}/{total}] {name}: {duration:g} s simulated in {wall:.1f} s wall", flush=True)
        return True
    tail = "".join(log.read_text(encoding="utf-8").splitlines(keepends=True)[-8:])
    print(f"[{index}/{total}] {name}: FAILED (exit {rc}); log {log}:\n{tail}", file=sys.stderr, flush=True)
    return False


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "experiments", nargs="*", type=Path, help="experiment files (default: the study, see STUDY)"
    )
    parser.add_argument(
        "--out", type=Path, default=ROOT / "report", help="report directory (default: report/)"
    )
    parser.add_argument(
        "--duration", type=float, help="simulated seconds of every run (default: each file's)"
    )
    parser.add_argument("--processes", action="store_true", help="each node its own process (default: one)")
    parser.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID of the suites (default: the environment's)"
    )
    parser.add_argument("--svg", action="store_true", help="SVG beside every PNG")
    parser.add_argument("--no-animation", action="store_true", help="skip the arm GIFs")
    args = parser.parse_args(argv)
    paths = args.experiments or [ROOT / "experiments" / f"{name}.yaml" for name in STUDY]
    if args.duration is not None and not args.duration > 0:
        parser.error("--duration must be > 0")
    try:
        plan = [(p, *experiment_name(p)) for p in paths]
    except ConfigurationError as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    names = [name for _, name, _ in plan]
    if len(set(names)) != len(names):
        print(f"compare: experiment names must differ, got {names}", file=sys.stderr)
        return EXIT_CONFIG
    bags_dir, logs_dir = args.out / "bags", args.out / "logs"
    logs_dir.mkdir(parents=True, exist_ok=True)
    bags_dir.mkdir(parents=True, exist_ok=True)
    try:
        for _, name, _ in plan:
            _clear_bag(bags_dir / name)
    except ConfigurationError as exc:  # a --out/bags/<name> that is not an earlier run's bag
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    total_sim = sum(args.duration or d for _, _, d in plan)
    form = "as separate processes" if args.processes else "in one process each"
    print(f"compare: {len(plan)} runs, {total_sim:g} s simulated in all, lockstep, {form}", flush=True)
    start = time.monotonic()
    done = []
    for i, (path, name, duration) in enumerate(plan, start=1):
        ok = run_one(
            i,
            len(plan),
            path,
            bags_dir / name,
            logs_dir / f"{name}.log",
            args.duration or duration,
            args.processes,
            args.domain_id,
        )
        if ok:
            done.append(bags_dir / name)
    runs_wall = time.monotonic() - start
    if not done:
        print("compare: no run completed", file=sys.stderr)
        return EXIT_FAILED
    print(f"compare: runs took {runs_wall:.0f} s; writing the report", flush=True)
    try:
        doc = report(
            done,
            args.out,
            svg=args.svg,
            animate=not args.no_animation,
            log=lambda text: print(text.replace("report:", "compare: report:"), flush=True),
        )
    except FlexlinkError as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_FAILED
    wall = time.monotonic() - start
    for m in doc["runs"]:
        final = ", ".join(f"{e:.3g}" if e is not None else "—" for e in m["joints"]["final_error_rad"])
        print(f"  {m['name']:<40} final joint error [rad] {final:<18} {outcome(m).replace('**', '')}")
    print(f"compare: done in {wall:.0f} s wall; report: {args.out / 'index.md'}", flush=True)
    return 0 if len(done) == len(plan) else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
