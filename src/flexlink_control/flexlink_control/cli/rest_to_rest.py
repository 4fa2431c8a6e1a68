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
from flexlink_control.studies.rest_to_rest import MOVES, RESIDUAL_WINDOW_S, Move, RunMetrics, ratios, study

ROOT = Path()  # experiments/ is the working directory's (the repository's)


def plot(results: list[RunMetrics], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for key in dict.fromkeys((r.preset, r.controller) for r in results):
        runs = [r for r in results if (r.preset, r.controller) == key]
        fig, ax = plt.subplots(figsize=(9, 4))
        for r in runs:
            line = ax.plot(r.t, 1e3 * r.tip_deflection_m, lw=0.9, label=r.shaper or "unshaped")[0]
            ax.axvline(r.move_time_s, color=line.get_color(), ls=":", lw=0.8)
        ax.set_xlabel("t [s] (dotted: the reference ends)")
        ax.set_ylabel("tip deflection [mm]")
        ax.set_title(f"{key[0]}, {key[1]}: tip deflection from the rigid arm's tip")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / f"{key[0]}_{key[1]}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def markdown(results: list[RunMetrics], moves: tuple[Move, ...]) -> str:
    lines = ["# Rest-to-rest study", ""]
    for m in moves:
        lines.append(
            f"- `{m.preset}`: θ = 0 → {list(m.target)} rad in {m.duration:g} s (quintic), residual "
            f"over the {RESIDUAL_WINDOW_S:g} s after the reference ends"
        )
    lines += [
        "",
        "| arm | controller | shaper | move time [s] | residual tip RMS [mm] | peak [mm] | shaped/unshaped "
        "| peak torque [N·m] | RMS torque [N·m] | overshoot [%] | left the model |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    ratio = ratios(results)

    def fmt(values: tuple[float, ...]) -> str:
        return ", ".join(f"{v:.3g}" for v in values)

    for r in results:
        rel = ratio.get((r.preset, r.controller, r.shaper))
        lines.append(
            f"| {r.preset} | {r.controller} | {r.shaper or '—'} | {r.move_time_s:.3f} "
            f"| {1e3 * r.residual_tip_rms_m:.3g} | {1e3 * r.residual_tip_peak_m:.3g} "
            f"| {'—' if rel is None else f'{rel:.3g}'} | {fmt(r.peak_torque_nm)} | {fmt(r.rms_torque_nm)} "
            f"| {fmt(r.overshoot_pct)} | {'yes' if r.left_model else 'no'} |"
        )
    return "\n".join(lines) + "\n"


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
