#!/usr/bin/env python3
"""The comparison study: run experiments through the node suite in lockstep, record each,
and write one report comparing them.

    .venv/bin/python scripts/compare.py                      # the study below → report/index.md
    .venv/bin/python scripts/compare.py experiments/deluca_energy.yaml experiments/deluca_force.yaml
    .venv/bin/python scripts/compare.py --serial             # one run after another, no dask
    .venv/bin/python scripts/compare.py --scheduler tcp://HOST:8786   # on an existing cluster

Each experiment runs through ``scripts/launch.py --lockstep`` (simulator, estimator when
the controller needs it, controller, recorder), in the real-time host (one process, one
loop, the recorder beside it) unless ``--processes``,
into ``<out>/bags/<name>``; its log goes to ``<out>/logs/<name>.log``. The runs are
independent jobs on dask.distributed (flexlink_control.studies.dispatch): by default a
LocalCluster of one worker per CPU; each run leases its own ROS domain id on its host
(``--domain-ids``). Progress (runs done, running, failed, ETA) is printed as it goes. A
run that fails, or whose worker dies, is run once more; if it fails again it is reported
and the others still run; the exit status is then 1. Then ``scripts/report.py`` turns
the bags into ``<out>/index.md``, ``metrics.json`` and the figures. Lockstep runs are
deterministic: the bags are the same serial or on a cluster.

The default study is the seed's §5.2.5 and §5.3.4 runs on ``book``, and the four
controllers and two baselines (joint PD, LQR on the Kalman estimate) on ``deluca`` under
the same 0.01 cos t joint disturbance (STUDY).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from flexlink_control.studies.dispatch import DispatchError, Job, add_backend_arguments, run_for_command_line
from flexlink_control.studies.jobs import LockstepRun, clear_bag, run_lockstep
from flexlink_control.studies.report import outcome, report
from flexlink_control.suite.experiment import load_experiment
from flexlink_msgs_py.errors import EXIT_CONFIG, EXIT_FAILED, ConfigurationError, FlexlinkError
from flexlink_msgs_py.runtime.domains import DEFAULT_RANGE, parse_range

ROOT = Path()  # experiments/ and report/ are the working directory's (the repository's)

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


def domain_range(args: argparse.Namespace) -> tuple[int, int]:
    """The ids the runs lease from: ``--domain-id N`` is the range N-N."""
    if args.domain_id is not None:
        return parse_range(str(args.domain_id))
    return parse_range(args.domain_ids)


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
    parser.add_argument(
        "--processes", action="store_true", help="each node its own process (default: the real-time host)"
    )
    parser.add_argument(
        "--domain-ids",
        default=f"{DEFAULT_RANGE[0]}-{DEFAULT_RANGE[1]}",
        help="ROS_DOMAIN_IDs the runs lease from, one per run at a time on a host (default %(default)s)",
    )
    parser.add_argument(
        "--domain-id", type=int, help="one ROS_DOMAIN_ID for every run (then runs wait for it)"
    )
    add_backend_arguments(parser)
    parser.add_argument("--svg", action="store_true", help="SVG beside every PNG")
    parser.add_argument("--no-animation", action="store_true", help="skip the arm GIFs")
    args = parser.parse_args(argv)
    paths = [p.resolve() for p in args.experiments or [ROOT / "experiments" / f"{n}.yaml" for n in STUDY]]
    if args.duration is not None and not args.duration > 0:
        parser.error("--duration must be > 0")
    try:
        domains = domain_range(args)
        plan = [(p, *experiment_name(p)) for p in paths]
    except ConfigurationError as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    names = [name for _, name, _ in plan]
    if len(set(names)) != len(names):
        print(f"compare: experiment names must differ, got {names}", file=sys.stderr)
        return EXIT_CONFIG
    out = args.out.resolve()
    bags_dir, logs_dir = out / "bags", out / "logs"
    logs_dir.mkdir(parents=True, exist_ok=True)
    bags_dir.mkdir(parents=True, exist_ok=True)
    try:
        for _, name, _ in plan:
            clear_bag(bags_dir / name)
    except ConfigurationError as exc:  # a --out/bags/<name> that is not an earlier run's bag
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    options = {"processes": args.processes, "domains": domains}
    runs = [
        LockstepRun.of_study(out, name, path, duration=args.duration or duration, **options)
        for path, name, duration in plan
    ]
    total_sim = sum(r.duration for r in runs)
    form = "as separate processes" if args.processes else "in the real-time host each"
    start = time.monotonic()
    jobs = [Job(r.name, run_lockstep, (r,), cost=r.duration) for r in runs]
    try:
        outcomes, _ = run_for_command_line(
            "compare",
            args,
            jobs,
            lambda where: f"{len(runs)} runs, {total_sim:g} s simulated in all, lockstep, {form}, {where}",
        )
    except DispatchError as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    runs_wall = time.monotonic() - start
    done = [bags_dir / o.key for o in outcomes if o.ok]
    if not done:
        print("compare: no run completed", file=sys.stderr)
        return EXIT_FAILED
    print(f"compare: runs took {runs_wall:.0f} s; writing the report", flush=True)
    try:
        doc = report(
            done,
            out,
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
    failed = [o.key for o in outcomes if not o.ok]
    if failed:
        print(
            f"compare: {len(failed)} run(s) failed: {', '.join(failed)} (logs in {logs_dir})", file=sys.stderr
        )
    print(f"compare: done in {wall:.0f} s wall; report: {out / 'index.md'}", flush=True)
    return 0 if not failed else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
