"""The Monte Carlo study's figures (histograms of each metric over the arms) and its markdown table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from flexlink_control.studies.montecarlo import PERCENTILES
from flexlink_sim.model.validity import ValidityBound

__all__ = ["histograms", "json_array", "markdown"]


def histograms(values: dict[str, np.ndarray], path: Path, svg: bool, title: str) -> list[Path]:
    panels = [
        ("error_rms_last_5s_rad", "joint error RMS, last 5 s [rad]", "joint"),
        ("settling_time_s", "settling time (2 %) [s]", "joint"),
        ("vibration_rms_last_5s_m", "first-mode RMS, last 5 s [m]", "link"),
        ("control_energy_N2m2s", "control effort ∫τ² dt [N²·m²·s]", "joint"),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    for ax, (key, label, what) in zip(axes.ravel(), panels, strict=True):
        for i, row in enumerate(values[key]):
            finite = row[np.isfinite(row)]
            if finite.size:
                (line,) = ax.plot([], [])
                ax.hist(finite, bins=30, alpha=0.5, color=line.get_color(), label=f"{what} {i + 1}")
                if np.isfinite(row[0]):
                    ax.axvline(row[0], color=line.get_color(), linestyle="--", linewidth=1)
        ax.set_xlabel(label)
        ax.set_ylabel("arms")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, title="dashed: nominal arm", title_fontsize=7)
    fig.suptitle(title)
    written = [path]
    fig.savefig(path, dpi=110)
    if svg:
        fig.savefig(path.with_suffix(".svg"))
        written.append(path.with_suffix(".svg"))
    plt.close(fig)
    return written


def json_array(values: np.ndarray) -> Any:
    """``values`` as nested lists, NaN (an arm that diverged or never settled) as None."""
    out = values.astype(object)
    out[~np.isfinite(values)] = None
    return out.tolist()


def markdown(result: dict[str, Any]) -> str:
    exp = result["experiment"]
    lines = [
        f"# Monte Carlo: {exp['name']} ({result['arms']} arms, ±{100 * result['spread']:g} %)",
        "",
        f"{exp['description']}. Preset `{exp['preset']}`, controller `{exp['controller']}`, "
        f"{result['duration_s']:g} s at {exp['rate_hz']:g} Hz, seed {result['seed']}. "
        f"Arm 0 is the nominal experiment. Diverged: {result['diverged']} of {result['arms']}; "
        f"left the small-deflection model ({ValidityBound().text()}): {result['left_model']}.",
        "",
        "| metric | joint/link | nominal | p5 | p50 | p95 | max | arms |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def fmt(v: float | None) -> str:
        return "—" if v is None else f"{v:.4g}"

    for key, s in result["summary"].items():
        for i, row in enumerate(s["per_joint_or_link"]):
            cells = [fmt(row["nominal"]), *(fmt(row[f"p{p}"]) for p in PERCENTILES), fmt(row["max"])]
            lines.append(f"| {key} | {i + 1} | " + " | ".join(cells) + f" | {row['arms']} |")
    lines += ["", "![histograms](histograms.png)", ""]
    return "\n".join(lines)
