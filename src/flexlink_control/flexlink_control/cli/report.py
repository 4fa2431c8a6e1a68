#!/usr/bin/env python3
"""A bag (or several) → figures in the manner of the seed's Figs. 5.3–5.9 and a metrics
table: the command line over :mod:`flexlink_control.studies.report` (its docstring lists the
figures and metrics).

    .venv/bin/python scripts/report.py BAG [BAG ...] [--out report] [--svg] [--no-animation]
    .venv/bin/python scripts/report.py BAG [BAG ...] --no-figures   # metrics.json and index.md only
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexlink_control.studies.report import report
from flexlink_msgs_py.errors import EXIT_CONFIG, FlexlinkError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("bags", nargs="+", type=Path, help="rosbag2 directories")
    parser.add_argument("--out", type=Path, default=Path("report"), help="output directory (default: report)")
    parser.add_argument("--svg", action="store_true", help="write SVG beside every PNG")
    parser.add_argument("--no-animation", action="store_true", help="skip the arm GIFs")
    parser.add_argument(
        "--no-figures", action="store_true", help="metrics.json and index.md only (no figure is drawn)"
    )
    parser.add_argument("--preset", help="the robot, for bags without experiment metadata")
    parser.add_argument("--setpoint", type=float, nargs="+", help="θ_d [rad], for bags without metadata")
    parser.add_argument("--instants", type=float, nargs="+", help="times [s] of the deformed-arm picture")
    args = parser.parse_args(argv)
    try:
        report(
            args.bags,
            args.out,
            args.svg,
            not args.no_animation,
            args.preset,
            args.setpoint,
            args.instants,
            draw=not args.no_figures,
        )
    except FlexlinkError as exc:  # a bag that cannot be read, a report that cannot be made
        print(f"report: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    print(f"report: {args.out / 'index.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
