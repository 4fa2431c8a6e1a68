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


def _scalar(value: Any) -> float:
    """A swept value on an axis: a per-joint list by its first entry."""
    return float(value[0] if isinstance(value, list) else value)


def _shown(value: Any) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in value) + "]" if isinstance(value, list) else f"{value:.4g}"


def figure(sweep: Sweep, results: list[dict[str, Any]], path: Path) -> None:
    """Each headline metric against the first swept key. A grid's other keys give one
    series per combination of their values (named in the legend); a random sample's
    second key colours the points (its colour bar)."""
    key, others = sweep.keys[0], sweep.keys[1:]
    xs = np.array([_scalar(p.values[key]) for p in sweep.points])
    groups: dict[str, list[int]] = {}
    for j, point in enumerate(sweep.points):
        label = ", ".join(f"{k} = {_shown(point.values[k])}" for k in others) if sweep.kind == "grid" else ""
        groups.setdefault(label, []).append(j)
    colour_key = others[0] if others and sweep.kind != "grid" else None
    fig, axes = plt.subplots(1, len(HEADLINE), figsize=(3.2 * len(HEADLINE), 3.6), constrained_layout=True)
    scatter = None
    for i, (ax, (title, _)) in enumerate(zip(axes, HEADLINE, strict=True)):
        ys = np.array(
            [np.nan if r["metrics"] is None else headline(r["metrics"])[i] for r in results], dtype=float
        )
        if colour_key is not None:
            colours = [_scalar(p.values[colour_key]) for p in sweep.points]
            scatter = ax.scatter(xs, ys, c=colours, cmap="viridis")
        else:
            for label, idx in groups.items():
                order = np.array(idx)[np.argsort(xs[idx])]
                ax.plot(xs[order], ys[order], "o-" if others else "o", label=label or None)
        ax.set_xlabel(key + ("[0]" if isinstance(sweep.points[0].values[key], list) else ""))
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
    if others and colour_key is None:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    if scatter is not None and colour_key is not None:
        listed = isinstance(sweep.points[0].values[colour_key], list)
        fig.colorbar(scatter, ax=list(axes), label=colour_key + ("[0]" if listed else ""))
    fig.suptitle(f"{sweep.experiment.name}: {len(sweep.points)} points")
    fig.savefig(path, dpi=110)
    plt.close(fig)
