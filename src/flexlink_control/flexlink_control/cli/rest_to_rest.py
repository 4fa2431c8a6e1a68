#!/usr/bin/env python3
"""The rest-to-rest study: one move per arm, every controller that applies, unshaped and
behind each input shaper (ZV, ZVD, ZVDD), on the pure core
(:mod:`flexlink_control.studies.rest_to_rest`; its docstring says what is run and measured).

    .venv/bin/python scripts/rest_to_rest.py [--out report/rest_to_rest] [--presets deluca single]

Writes ``metrics.json``, ``metrics.md`` (the table, and the residual-vibration ratio
shaped/unshaped per controller) and one overlay figure of the tip deflection per arm and
controller.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from flexlink_control.reference.shaping import SHAPERS
from flexlink_control.studies.rest_to_rest import MOVES, Move, study
from flexlink_control.studies.rest_to_rest_report import markdown, plot

ROOT = Path()  # experiments/ is the working directory's (the repository's)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("report/rest_to_rest"), help="output directory")
    parser.add_argument("--presets", nargs="+", default=[m.preset for m in MOVES], help="arms to run")
    parser.add_argument("--controllers", nargs="+", help="only these controllers (default: all that apply)")
    parser.add_argument("--shapers", nargs="+", default=["none", *SHAPERS], help="none and/or shapers")
    parser.add_argument(
        "--experiments", type=Path, default=ROOT / "experiments", help="where the gains come from"
    )
    args = parser.parse_args(argv)
    known = {m.preset: m for m in MOVES}
    unknown = [p for p in args.presets if p not in known]
    if unknown:
        parser.error(f"--presets: no move for {unknown[0]!r} (there are {', '.join(known)})")
    bad = [s for s in args.shapers if s != "none" and s not in SHAPERS]
    if bad:
        parser.error(f"--shapers: {bad[0]!r} is not none, {', '.join(SHAPERS)}")
    moves = []
    for preset in args.presets:
        move = known[preset]
        names = tuple(c for c in move.controllers if args.controllers is None or c in args.controllers)
        if names:
            moves.append(Move(move.preset, move.target, move.duration, names))
    if not moves:
        parser.error("--controllers: none of them applies to the arms asked for")
    shapers = tuple("" if s == "none" else s for s in args.shapers)
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results = study(args.experiments, tuple(moves), shapers)
    figures = plot(results, args.out)
    (args.out / "metrics.json").write_text(json.dumps([r.to_json() for r in results], indent=2) + "\n")
    text = markdown(results, tuple(moves))
    (args.out / "metrics.md").write_text(text)
    print(text)
    print(
        f"wrote {args.out}/metrics.md, metrics.json and {len(figures)} figures "
        f"({len(results)} runs in {time.perf_counter() - start:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
