"""The rest-to-rest study's figures (residual vibration and torques per arm) and its markdown table."""

from __future__ import annotations

from pathlib import Path

from flexlink_control.studies.rest_to_rest import RESIDUAL_WINDOW_S, Move, RunMetrics, ratios

__all__ = ["markdown", "plot"]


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
