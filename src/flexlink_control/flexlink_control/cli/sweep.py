#!/usr/bin/env python3
"""A parameter sweep: one experiment, run through the suite in lockstep at every point of
the grid or random sample its ``sweep:`` block names, and one table of the results.

    .venv/bin/python scripts/sweep.py experiments/deluca_energy_sweep.yaml
    .venv/bin/python scripts/sweep.py FILE --duration 5 --serial
    .venv/bin/python scripts/sweep.py FILE --scheduler tcp://HOST:8786   # on an existing cluster
    .venv/bin/python scripts/sweep.py FILE --list                        # the points; nothing runs

The file format is flexlink_control.studies.sweep's. Every point is written as an experiment file
(``<out>/points/<point>.yaml``, and a robot file beside it when ``robot.*`` varies) and
validated before anything runs. Each point runs through ``scripts/launch.py --lockstep``
into ``<out>/bags/<point>`` (log: ``<out>/logs/<point>.log``) as an independent job on
dask.distributed (flexlink_control.studies.dispatch: a LocalCluster of one worker per CPU by
default), in a ROS domain leased for it on its host; the worker then reads the bag and
returns the report's metrics. A point that fails, or whose worker dies, is run once more,
then reported; the others still run (exit status 1). Writes ``<out>/sweep.json`` (every
point's values and metrics), ``<out>/sweep.md`` (the table) and ``<out>/sweep.png``
(the headline metrics against the first varied key). Default ``--out``:
``report/sweep/<experiment name>``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from flexlink_control.studies.dispatch import DispatchError, Job, add_backend_arguments, run_for_command_line
from flexlink_control.studies.jobs import LockstepRun, clear_bag, run_and_measure
from flexlink_control.studies.sweep import load_sweep, table_rows, write_points
from flexlink_control.studies.sweep_report import figure, markdown
from flexlink_msgs_py.errors import EXIT_CONFIG, EXIT_FAILED, ConfigurationError
from flexlink_msgs_py.runtime.domains import DEFAULT_RANGE, parse_range

ROOT = Path()  # report/ is the working directory's (the repository's)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("sweep", type=Path, help="an experiment file with a sweep: block")
    parser.add_argument("--out", type=Path, help="output directory (default: report/sweep/<name>)")
    parser.add_argument("--duration", type=float, help="simulated seconds of every run (default: the file's)")
    parser.add_argument("--processes", action="store_true", help="each node its own process (default: one)")
    parser.add_argument(
        "--domain-ids",
        default=f"{DEFAULT_RANGE[0]}-{DEFAULT_RANGE[1]}",
        help="ROS_DOMAIN_IDs the runs lease from, one per run at a time on a host (default %(default)s)",
    )
    parser.add_argument("--list", action="store_true", help="write and list the points, run nothing")
    add_backend_arguments(parser)
    args = parser.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        parser.error("--duration must be > 0")
    try:
        domains = parse_range(args.domain_ids)
        sweep = load_sweep(args.sweep.resolve())
        out = (args.out or ROOT / "report" / "sweep" / sweep.experiment.name).resolve()
        files = write_points(sweep, out / "points")
        for point in sweep.points:
            clear_bag(out / "bags" / point.name)
    except ConfigurationError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    if args.list:
        for cells in table_rows(sweep.keys, sweep.points):
            print(
                f"{cells[0]}: " + ", ".join(f"{k} = {c}" for k, c in zip(sweep.keys, cells[1:], strict=True))
            )
        print(f"sweep: {len(files)} points written to {out / 'points'}")
        return 0
    (out / "bags").mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    duration = args.duration or sweep.experiment.duration
    options = {
        "duration": duration,
        "processes": args.processes,
        "domains": domains,
    }
    runs = [
        LockstepRun.of_study(out, p.name, file, **options)
        for p, file in zip(sweep.points, files, strict=True)
    ]
    start = time.monotonic()
    jobs = [Job(r.name, run_and_measure, (r,), cost=r.duration) for r in runs]
    try:
        outcomes, what = run_for_command_line(
            "sweep",
            args,
            jobs,
            lambda where: (
                f"{sweep.experiment.name}: {len(runs)} points ({', '.join(sweep.keys)}), "
                f"{duration:g} s each, lockstep, {where}"
            ),
        )
    except DispatchError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    wall = time.monotonic() - start
    results = [
        {
            "name": p.name,
            "values": p.values,
            "duration_s": duration,
            "metrics": o.value["metrics"] if o.ok else None,
            "error": o.error,
            "attempts": o.attempts,
            "ran_on": o.where,
        }
        for p, o in zip(sweep.points, outcomes, strict=True)
    ]
    doc = {
        "experiment": str(sweep.source),
        "name": sweep.experiment.name,
        "kind": sweep.kind,
        "keys": list(sweep.keys),
        "wall_s": wall,
        "ran": what,
        "points": results,
    }
    (out / "sweep.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    (out / "sweep.md").write_text(markdown(sweep, results, wall, what), encoding="utf-8")
    figure(sweep, results, out / "sweep.png")
    failed = [o.key for o in outcomes if not o.ok]
    if failed:
        print(
            f"sweep: {len(failed)} point(s) failed: {', '.join(failed)} (logs in {out / 'logs'})",
            file=sys.stderr,
        )
    print(f"sweep: done in {wall:.0f} s wall; table: {out / 'sweep.md'}", flush=True)
    return EXIT_FAILED if failed else 0


if __name__ == "__main__":
    sys.exit(main())
