"""The model-level study's figures (one per case) and its markdown table."""

from __future__ import annotations

from pathlib import Path

from flexlink_control.studies.model_study import THETA_D, RunResult, StudyCase
from flexlink_sim.model.dynamics import ArmModel
from flexlink_sim.model.validity import LOST_TIP_SLOPE

__all__ = ["markdown", "plot"]


def plot(exp: StudyCase, model: ArmModel, result: RunResult, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, xs = result.t, result.x
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for j in range(2):
        axes[0, 0].plot(t, xs[:, j], label=f"θ{j + 1}")
        axes[0, 0].axhline(THETA_D[j], ls="--", lw=0.8, color=f"C{j}")
        axes[1, 0].plot(t, xs[:, model.n_coordinates + j], label=rf"$\dot{{\theta}}_{{{j + 1}}}$")
        axes[1, 1].plot(t, result.tau[:, j], label=f"T{j + 1}")
    for k in range(model.n_coordinates - model.n_links):
        link, mode = divmod(k, 2)
        axes[0, 1].plot(t, xs[:, model.n_links + k], label=f"v{link + 1}{mode + 1}")
    titles = [
        "joint angles [rad]",
        "vibration modes v [m]",
        "joint velocities [rad/s]",
        "joint torques [N·m]",
    ]
    for ax, title in zip(axes.flat, titles, strict=True):
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{exp.name}: inverse dynamics ({exp.seed_ref})")
    fig.tight_layout()
    path = out / f"{exp.name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def markdown(rows: list[dict[str, object]]) -> str:
    head = (
        "| experiment | seed | disturbance [N·m] | settling 2 % [s] | final error [rad] "
        "| RMS error, last 5 s [rad] | RMS vibration, last 5 s [m] | peak torque [N·m] |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )

    def fmt(values: object) -> str:
        assert isinstance(values, list)
        return ", ".join(f"{v:.3g}" for v in values)

    lines = []
    for r in rows:
        if r["diverged_at_s"] is not None:
            lost = f"lost the model (tip slope > {LOST_TIP_SLOPE} rad) at t = {r['diverged_at_s']:.2f} s"
            lines.append(
                f"| {r['experiment']} | {r['seed']} | {r['disturbance_Nm']} | {lost} | | | "
                f"| {fmt(r['peak_torque_Nm'])} |"
            )
            continue
        lines.append(
            f"| {r['experiment']} | {r['seed']} | {r['disturbance_Nm']} | {fmt(r['settling_time_2pct_s'])} "
            f"| {fmt(r['final_joint_error_rad'])} | {fmt(r['rms_joint_error_last5s_rad'])} "
            f"| {r['rms_vibration_last5s']:.3g} | {fmt(r['peak_torque_Nm'])} |"
        )
    return head + "\n".join(lines) + "\n"
