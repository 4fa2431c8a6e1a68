#!/usr/bin/env python3
"""Identify an arm's physical parameters from a bag: simulate the model under the recorded
torques, fit the free parameters by output error, and write a robot file the suite takes
(the command line over :mod:`flexlink_control.studies.identify`; the method:
:mod:`flexlink_sim.simulation.identification`; docs/identify.md).

    .venv/bin/python scripts/identify.py BAG --free link_flexural_rigidity modal_damping_ratio \\
        payload_mass 'hub_inertia[0]' --validate BAG2 --out identified

A free parameter is a robot key: KEY[i] frees entry i (0-based), KEY every entry by one
common factor. Free: link_flexural_rigidity, modal_damping_ratio, hub_inertia, payload_mass.
The bag needs joint_states with effort (the torque applied); strain is used when it is
there. Exit 2 for a request or a bag that cannot give a fit, 1 for a fit that did not
converge.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexlink_control.studies.identify import run, write
from flexlink_msgs_py.errors import EXIT_CONFIG, EXIT_FAILED, FlexlinkError
from flexlink_sim.simulation.identification import NotConvergedError, estimates_table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="identify.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("bag", type=Path, help="the rosbag2 of an excitation run")
    parser.add_argument("--free", nargs="+", required=True, metavar="KEY", help="the parameters to fit")
    parser.add_argument(
        "--start",
        help="the robot the fit starts from: a preset or a robot file (default: the bag's experiment's)",
    )
    parser.add_argument(
        "--validate", nargs="+", type=Path, default=[], metavar="BAG", help="cross-validation bags"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("identified"), help="output directory (default: identified)"
    )
    parser.add_argument("--max-evaluations", type=int, default=40, help="the optimiser's budget (default 40)")
    parser.add_argument("--no-figures", action="store_true", help="the files only, no figure")
    parser.add_argument(
        "--no-strain", action="store_true", help="fit on the joints alone (leave the bag's strain out)"
    )
    args = parser.parse_args(argv)
    if args.max_evaluations < 1:
        parser.error("--max-evaluations must be >= 1")
    try:
        done = run(args.bag, args.start, args.free, args.validate, args.max_evaluations, not args.no_strain)
        files = write(done, args.out, figures=not args.no_figures)
    except NotConvergedError as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except FlexlinkError as exc:  # a bag or a request that cannot give a fit
        print(f"identify: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    r = done.result
    print(
        f"identify: {len(r.estimates)} parameter(s) of {done.start.name} from {args.bag}: {r.rollouts} "
        f"simulations of the bag, {r.wall_s:.1f} s"
    )
    for row in estimates_table(r):
        print(
            f"  {row['name']:<28} {row['start']:>11.6g} -> {row['value']:<11.6g} "
            f"± {row['standard_error']:.2g} {row['units']}"
        )
    for c, name in enumerate(r.channels):
        print(f"  {name:<12} RMS {r.rms[c]:.3g} (start {r.rms_start[c]:.3g}), noise floor {r.noise[c]:.3g}")
    for bag, fitted, start in done.validations:
        shown = ", ".join(
            f"{n} {a:.2f} ({b:.2f})"
            for n, a, b in zip(fitted.channels, fitted.ratio, start.ratio, strict=True)
        )
        print(f"  validation {bag}: RMS/σ fitted (start) {shown}")
    print(f"identify: {files['robot']} ({files['markdown']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
