"""A sweep's table (the headline metrics per point, as markdown) and its figure."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from flexlink_control.studies.sweep import Sweep, table_rows

__all__ = ["HEADLINE", "figure", "headline", "markdown"]


#: the table's columns: (title, metric path, how a per-joint list is reduced)
HEADLINE = (
    ("max final joint error [rad]", ("joints", "final_error_rad")),
    ("max joint error RMS, last 5 s [rad]", ("joints", "steady_state_error_rms_rad")),
    ("max modal coordinate RMS, last 5 s", ("vibration", "rms_last_5s")),
    ("max peak torque [N m]", ("torque", "peak_Nm")),
    ("max settling time [s]", ("joints", "settling_time_s")),
)


def headline(metrics: dict[str, Any]) -> list[float | None]:
    """The largest entry of each headline metric (None: not defined, e.g. never settled)."""
    out: list[float | None] = []
    for _, (section, key) in HEADLINE:
        values = (metrics.get(section) or {}).get(key) or []
        finite = [abs(v) for v in values if v is not None]
        out.append(max(finite) if finite and len(finite) == len(values) else None)
    return out


def markdown(sweep: Sweep, results: list[dict[str, Any]], wall: float, backend: str) -> str:
    exp = sweep.experiment
    lines = [
        f"# Sweep: {exp.name} ({len(sweep.points)} points, {sweep.kind})",
        "",
        f"{exp.description or exp.name}. Preset `{exp.preset}`, controller `{exp.controller['name']}`, "
        f"lockstep, {results[0]['duration_s']:g} s each; ran {backend} in {wall:.0f} s.",
        "",
        "| point | "
        + " | ".join(f"`{k}`" for k in sweep.keys)
        + " | "
        + " | ".join(t for t, _ in HEADLINE)
        + " |",
        "|" + "---|" * (1 + len(sweep.keys) + len(HEADLINE)),
    ]
    for cells, r in zip(table_rows(sweep.keys, sweep.points), results, strict=True):
        values = ["FAILED"] * len(HEADLINE) if r["metrics"] is None else [
            "—" if v is None else f"{v:.4g}" for v in headline(r["metrics"])
        ]  # fmt: skip
        if r["metrics"] is not None and r["metrics"]["diverged"]:
            values[0] += " (diverged)"
        lines.append("| " + " | ".join(cells + values) + " |")
    return "\n".join(lines) + "\n\n![headline metrics](sweep.png)\n"


def figure(sweep: Sweep, results: list[dict[str, Any]], path: Path) -> None:
    key = sweep.keys[0]

    def x_of(value: Any) -> float:
        return float(value[0] if isinstance(value, list) else value)

    xs = [x_of(p.values[key]) for p in sweep.points]
    fig, axes = plt.subplots(1, len(HEADLINE), figsize=(3.2 * len(HEADLINE), 3.2), constrained_layout=True)
    for i, (ax, (title, _)) in enumerate(zip(axes, HEADLINE, strict=True)):
        ys = [np.nan if r["metrics"] is None else headline(r["metrics"])[i] for r in results]
        ax.plot(xs, [np.nan if y is None else y for y in ys], "o")
        ax.set_xlabel(key + ("[0]" if isinstance(sweep.points[0].values[key], list) else ""))
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{sweep.experiment.name}: {len(sweep.points)} points")
    fig.savefig(path, dpi=110)
    plt.close(fig)
