#!/usr/bin/env python3
"""Figures and metrics from recorded flexlink runs (rosbag2 directories of scripts/launch.py).

    .venv/bin/python scripts/report.py bags/run1 [bags/run2 ...] [--out report] [--svg]

Reads the bags with ``rosbags`` (no ROS graph needed) and writes, under ``--out``:

- ``index.md``: the metrics table and every figure, one section per run;
- ``metrics.json``: the same metrics, per run, with units in the key names;
- ``<run>/``: per run, in the manner of the seed's Figs. 5.3–5.9: ``joints.png`` (θ, θ̇
  against the reference followed), ``modes.png`` (each link's vibration modes; Kalman estimates
  dashed), ``estimates.png`` (estimate, dashed, over the truth, wide and pale, when an
  estimator ran),
  ``torques.png``, ``model_term.png`` (f̂ of θ̈ = f + N11 τ on the state the controller
  used, against the true f: Fig. 5.9b; inverse dynamics and sliding mode), ``force.png``
  and ``tip_path.png`` (force runs), ``arm.png`` (the deformed arm at chosen instants)
  and ``arm.gif`` (its animation);
- ``overlay_<preset>_*.png`` when several runs share a preset (a robot file: its stem):
  joint errors, first modes and torques, one colour per run and one line style per
  controller (a run's live switches: dash-dotted lines in its colour).

The experiment (preset, controller, gains, set-point, contact surface) comes from the
bag's metadata, written there by the recorder; ``--preset`` and ``--setpoint`` stand in
for bags recorded otherwise. A missing, empty or corrupt bag, or one without the
topics a report needs, is an error that names what is wrong (exit status 2).

Every time plot marks a live controller switch (``controller_handoff``: a vertical
line, "→ the node that took over"); the torque figure's title, the table's controller
column and ``metrics.json`` (``commanded_by``) name who actually commanded each interval:
the recorder keeps each command publisher's spans (:mod:`flexlink_msgs_py.bag.sources`), and
a controller's hand-over status names the plugin it hosts (an outside node: its name).
Windows shorter than stated (a run shorter than 5 s) fall back to the whole run, and
``metrics.json`` (``windows``) and ``index.md`` give the window used.

Metrics (per joint unless said): settling time into a 2 % band of the step, overshoot
[% of the step], final error and its RMS over the last 5 s, IAE ∫|e| dt (e = θ − θ_d with
θ_d the reference the controller followed: :meth:`Run.reference`), RMS of each
vibration mode over the last 5 s, peak and RMS command torque, control energy ∫τ² dt,
the relative RMS error of the mode estimates over t ≥ 5 s, the contact force over the
last 2 s against F_d, and the simulator's missed periods, watchdog trips, rejected
commands and divergence from /diagnostics; and, on arms with physical mode shapes, the
largest link-tip slope and deflection ratio w/L: a run beyond the simulator's validity
bound (:mod:`flexlink_sim.model.validity`: 0.15 rad, w/L 0.1 by default) has left the
small-deflection model, and the table says so.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import re
import textwrap
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from flexlink_control.studies import metrics
from flexlink_msgs_py.bag.reader import Commander, RunData, read_run
from flexlink_msgs_py.bag.sources import changed_hands
from flexlink_msgs_py.errors import InputError
from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model, joint_dynamics
from flexlink_sim.model.params import PresetError, load_preset
from flexlink_sim.model.validity import ValidityBound, deflection_figures, outside

LAST_WINDOW_S = 5.0  # steady-state and residual-vibration window
FORCE_WINDOW_S = 2.0
ESTIMATE_FROM_S = 5.0  # the filter's start-up is excluded from its error
MAX_PLOT_POINTS = 4000
LINE_STYLES = {
    "inverse_dynamics": "-",
    "sliding_mode": "--",
    "energy": "-.",
    "force": ":",
    "joint_pd": (0, (5, 1, 1, 1)),
}
MODEL_BASED = ("inverse_dynamics", "sliding_mode")


class ReportError(InputError):
    """A run cannot be reported: what is missing is in the message."""


@dataclass
class Run:
    """A bag and what it ran."""

    data: RunData
    name: str
    preset: str
    controller: str
    state_source: str
    description: str
    setpoint: np.ndarray  # (n,) final θ_d [rad]
    model: ArmModel | None
    contact: dict[str, Any]
    force_setpoint: float | None

    @property
    def t(self) -> np.ndarray:
        return self.data.true_state.t

    @property
    def n(self) -> int:
        return self.data.n_joints

    def theta(self) -> np.ndarray:
        return self.data.true_state.position[:, : self.n]

    def theta_dot(self) -> np.ndarray:
        return self.data.true_state.velocity[:, : self.n]

    def mode_names(self) -> list[str]:
        return list(self.data.true_state.names[self.n :])

    def reference(self) -> np.ndarray:
        """θ_d at each true-state sample ``(k, n)``: the reference the controller followed
        for that state (its ``joint_command``; the last one held over a state it did not
        answer), else joint_reference's first point held, else the set-point."""
        d = self.data
        ref = np.tile(self.setpoint, (self.t.size, 1))
        for t_ref, values in ((d.reference_t, d.reference), (d.followed_t, d.followed)):
            if t_ref is not None and values is not None:
                idx = np.searchsorted(t_ref, self.t, side="right") - 1
                have = idx >= 0
                ref[have] = values[idx[have]]
        return ref

    def contact_normal(self) -> np.ndarray:
        normal = np.asarray(self.contact.get("normal", [1.0, 0.0]), dtype=float)
        return np.asarray(normal / np.linalg.norm(normal))

    def force_target(self) -> float | None:
        """F_d [N] in effect at the end: the last ``force_reference`` (which overrides the
        parameter) along the normal, else the experiment's ``force_setpoint``; ``None``
        if the bag says neither."""
        ref = self.data.force_reference
        if ref is not None and ref.size:
            return float(ref[-1] @ self.contact_normal())
        return self.force_setpoint

    def divergence(self) -> tuple[float, str] | None:
        """When [s] and why the simulator stopped integrating, from its ERROR diagnostic
        (its ``sim_time_s``, else the time the diagnostic was recorded)."""
        for diag in self.data.diagnostics:
            if diag.level == 2 and diag.message.startswith("integration stopped"):
                t = diag.t
                if self.data.experiment.get("mode") == "lockstep":  # stamps are sim time
                    with contextlib.suppress(KeyError, ValueError):
                        t = float(diag.values["sim_time_s"]) - self.data.t0_ns * 1e-9  # t0: sim time 0
                return t, diag.message.removeprefix("integration stopped: ")
        return None


def describe(data: RunData, preset: str | None = None, setpoint: Sequence[float] | None = None) -> Run:
    """What ran, from the bag's metadata and the overrides; errors name what is missing."""
    try:
        return _describe(data, preset, setpoint)
    except (TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, ReportError):
            raise
        raise ReportError(f"{data.path}: the bag's experiment metadata is malformed: {exc}") from exc


def _describe(data: RunData, preset: str | None, setpoint: Sequence[float] | None) -> Run:
    exp = data.experiment
    n = data.n_joints
    preset = preset or exp.get("preset")
    if setpoint is None:
        if exp.get("setpoint") is not None:
            setpoint = exp["setpoint"]
        elif data.reference is not None:
            setpoint = data.reference[-1]
        else:
            raise ReportError(
                f"{data.path}: the bag has no experiment metadata and no joint_reference; "
                "give --setpoint (and --preset)"
            )
    sp = np.asarray(setpoint, dtype=float)
    if sp.shape != (n,):
        raise ReportError(f"{data.path}: set-point {sp.tolist()} does not have {n} joints")
    model = None
    if preset:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NonPhysicalModelWarning)
                model = build_model(load_preset(preset))
        except PresetError as exc:
            raise ReportError(f"{data.path}: preset {preset!r}: {exc}") from exc
        if model.n_coordinates != len(data.true_state.names):
            raise ReportError(
                f"{data.path}: preset {preset!r} has {model.n_coordinates} coordinates, "
                f"the bag's sim/true_state {len(data.true_state.names)}"
            )
    controller = dict(exp.get("controller") or {})
    force = controller.get("force_setpoint")
    return Run(
        data=data,
        name=str(exp.get("name") or data.path.name),
        preset=str(preset or "unknown"),
        controller=str(controller.get("name", "unknown")),
        state_source=str(controller.get("state_source", exp.get("state_source", "truth"))),
        description=str(exp.get("description", "")),
        setpoint=sp,
        model=model,
        contact=dict(exp.get("contact") or {}),
        force_setpoint=float(force) if force is not None else None,
    )


# -- metrics --------------------------------------------------------------------------


def _floats(values: Any) -> list[float | None]:
    out: list[float | None] = []
    for v in np.atleast_1d(np.asarray(values, dtype=object)):
        out.append(None if v is None or not math.isfinite(float(v)) else float(v))
    return out


def _last_status(run: Run) -> dict[str, dict[str, Any]]:
    nodes: dict[str, dict[str, Any]] = {}
    for diag in run.data.diagnostics:
        nodes[diag.name] = {"level": diag.level, "message": diag.message, "values": dict(diag.values)}
    return nodes


def _int(values: dict[str, str], key: str) -> int | None:
    try:
        return int(values[key])
    except (KeyError, ValueError):
        return None


def _gid_text(gid: str) -> str:
    """``, GID 0110…`` for a publisher told by its GID; '' for a hosted node (no GID)."""
    return f", GID `{gid}`" if gid else ""


def _commander(c: Commander) -> dict[str, Any]:
    return {
        "from_s": c.t_from,
        "to_s": c.t_to,
        "controller": c.label,
        "node": c.node,
        "gid": c.gid,
        "commands": c.commands,
    }


def compute_metrics(run: Run) -> dict[str, Any]:
    """Every metric of one run (see the module docstring), JSON-ready."""
    t, n = run.t, run.n
    theta = run.theta()
    ref = run.reference()
    e = theta - ref
    last = metrics.window(t, LAST_WINDOW_S)
    out: dict[str, Any] = {
        "name": run.name,
        "bag": str(run.data.path),
        "preset": run.preset,
        "controller": run.controller,
        "commanded_by": [_commander(c) for c in run.data.commanders()],
        # a name two publishers commanded under: a restarted node, or one that took its name
        "names_changed_hands": changed_hands((c.node, c.gid) for c in run.data.commanders()),
        "state_source": run.state_source,
        "mode": run.data.experiment.get("mode"),
        "duration_s": float(t[-1] - t[0]),
        "recorded_from_s": run.data.recorded_from_s,  # > 0: the recorder missed the first steps
    }
    out["skipped_messages"] = [
        {"topic": k.topic, "reason": k.reason, "count": k.count, "of": k.of, "publishers": list(k.publishers)}
        for k in run.data.skipped
    ]
    div = run.divergence()
    out["diverged"] = {"t_s": div[0], "reason": div[1]} if div else None
    joint_target = run.controller != "force"  # the force law has no joint set-point
    none = [None] * n
    out["joints"] = {
        "names": list(run.data.true_state.names[:n]),
        "setpoint_rad": _floats(run.setpoint),
        "settling_time_s": metrics.settling_time(t, theta, ref[-1], theta[0]) if joint_target else none,
        "overshoot_percent": metrics.overshoot_percent(theta, ref[-1], theta[0]) if joint_target else none,
        "final_error_rad": _floats(e[-1]) if joint_target else none,
        "steady_state_error_rms_rad": _floats(metrics.rms(e[last])) if joint_target else none,
        "iae_rad_s": _floats(metrics.iae(t, e)) if joint_target else none,
    }
    modes = run.data.true_state.position[:, n:]
    out["vibration"] = {"names": run.mode_names(), "rms_last_5s": _floats(metrics.rms(modes[last]))}
    # the windows actually used: "last 5 s" of a 2 s run is the whole run
    out["windows"] = {"steady_s": [float(t[last][0]), float(t[-1])], "force_s": None}
    out["model_validity"] = None
    if _physical(run):  # the book's (5.86) coordinates are not deflections: no slope bound
        assert run.model is not None
        bound = validity_bound(run)
        slopes, ratios = deflection_figures(run.model.kinematics, run.data.true_state.position)
        left = np.flatnonzero(outside(bound, slopes, ratios))
        out["model_validity"] = {
            "max_tip_slope_rad": _floats(np.max(slopes, axis=0)),
            "max_deflection_ratio": _floats(np.max(ratios, axis=0)),
            "bound": {
                "max_tip_slope_rad": bound.max_tip_slope,
                "max_deflection_ratio": bound.max_deflection_ratio,
            },
            "left_at_s": float(t[left[0]]) if left.size else None,
            "fraction_outside": float(left.size / max(len(t), 1)),
        }
    ct, tau = run.data.command_t, run.data.command
    out["torque"] = {
        "peak_Nm": _floats(np.max(np.abs(tau), axis=0)),
        "rms_Nm": _floats(metrics.rms(tau)),
        "control_energy_N2m2s": _floats(metrics.control_energy(ct, tau)),
    }
    out["estimation"] = None
    est = run.data.state_estimate
    if est is not None:
        _, i_true, i_est = np.intersect1d(t, est.t, return_indices=True)
        cols = [est.column(name) for name in run.mode_names()]
        t_common = t[i_true]
        start = ESTIMATE_FROM_S if t_common[-1] - t_common[0] >= 2 * ESTIMATE_FROM_S else t_common[0]
        keep = t_common >= start
        out["estimation"] = {
            "window_s": [float(start), float(t_common[-1])],
            "mode_relative_rms_error": metrics.relative_rms_error(
                est.position[i_est][keep][:, cols], modes[i_true][keep]
            ),
            "samples": int(keep.sum()),
        }
    out["force"] = None
    if run.contact and run.data.contact_force is not None and run.data.contact_t is not None:
        normal = run.contact_normal()
        fn = run.data.contact_force @ normal
        w = metrics.window(run.data.contact_t, FORCE_WINDOW_S)
        touching = np.flatnonzero(fn > 0.0)
        fd = run.force_target()
        mean = float(np.mean(fn[w]))
        out["windows"]["force_s"] = [float(run.data.contact_t[w][0]), float(run.data.contact_t[w][-1])]
        out["force"] = {
            "setpoint_N": fd,
            "mean_last_2s_N": mean,
            "std_last_2s_N": float(np.std(fn[w])),
            "error_N": None if fd is None else mean - fd,
            "error_percent": None if not fd else 100.0 * (mean - fd) / fd,
            "first_contact_s": float(run.data.contact_t[touching[0]]) if touching.size else None,
        }
    nodes = _last_status(run)
    sim: dict[str, Any] = next(
        (v["values"] for k, v in nodes.items() if k.rsplit("/", 1)[-1] == "simulator"), {}
    )
    rtf = sim.get("real_time_factor")
    out["diagnostics"] = {
        "missed_periods": _int(sim, "missed_periods"),
        "watchdog_trips": _int(sim, "watchdog_trips"),
        "rejected_commands": _int(sim, "rejected_commands"),
        "steps": _int(sim, "steps"),
        "validity_steps_outside": _int(sim, "validity_steps_outside"),
        "real_time_factor": float(rtf) if rtf else None,
        "nodes": nodes,
    }
    return out


# -- figures --------------------------------------------------------------------------


def _decimate(k: int) -> slice:
    return slice(None, None, max(1, math.ceil(k / MAX_PLOT_POINTS)))


def _mark_divergence(run: Run, axes: Sequence[Any]) -> None:
    div = run.divergence()
    if div:
        for ax in axes:
            ax.axvline(div[0], color="red", lw=0.8, ls=":")
        axes[0].annotate(
            f"integration stopped at {div[0]:.2f} s",
            (div[0], 1.0),
            xycoords=("data", "axes fraction"),
            ha="left",
            va="top",
            color="red",
            fontsize=8,
        )


def _mark_switches(run: Run, axes: Sequence[Any]) -> None:
    """A vertical line at every live controller switch, named on the top panel."""
    for t, name in run.data.switches():
        for ax in axes:
            ax.axvline(t, color="purple", lw=0.9, ls="-.", alpha=0.8)
        axes[0].annotate(
            f"→ {name.rsplit('/', 1)[-1]}",
            (t, 0.02),
            xycoords=("data", "axes fraction"),
            ha="left",
            va="bottom",
            color="purple",
            fontsize=8,
        )


def mode_unit(run: Run) -> str:
    """Unit of the modal coordinates: tip deflection [m] for the assumed-modes model; the
    book's (5.86) coordinates have none stated."""
    return "[m]" if _physical(run) else "[(5.86) units]"


def _save(fig: Any, path: Path, svg: bool, bottom: float = 0.0) -> list[Path]:
    fig.tight_layout(rect=(0.0, bottom, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    written = [path]
    if svg:
        fig.savefig(path.with_suffix(".svg"))
        written.append(path.with_suffix(".svg"))
    plt.close(fig)
    return written


#: characters per line of a figure's title: an 8-inch figure holds ~80 at 12 pt
TITLE_WIDTH = 72


def _title(run: Run, what: str) -> str:
    """``run: what``, wrapped to :data:`TITLE_WIDTH` (a long one, e.g. a torque figure that
    names every controller that commanded, is not clipped at the figure's edge)."""
    return textwrap.fill(f"{run.name}: {what}", TITLE_WIDTH)


def _finish(
    run: Run, fig: Any, axes: Any, path: Path, svg: bool, title: str, legend_size: float | None = 8
) -> list[Path]:
    """Grid and legend on every panel of a time-series figure, the time axis, the title
    and the divergence mark; then save it."""
    panels = list(np.ravel(axes))
    for ax in panels:
        ax.grid(alpha=0.3)
        if legend_size:
            ax.legend(loc="best", fontsize=legend_size, ncol=2)
    panels[-1].set_xlabel("t [s]")
    panels[0].set_title(_title(run, title))
    _mark_divergence(run, panels)
    _mark_switches(run, panels)
    return _save(fig, path, svg)


def fig_joints(run: Run, path: Path, svg: bool) -> list[Path]:
    s = _decimate(run.t.size)
    t, ref = run.t[s], run.reference()[s]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i in range(run.n):
        (line,) = axes[0].plot(t, run.theta()[s, i], label=f"θ{i + 1}")
        axes[0].plot(t, ref[:, i], color=line.get_color(), ls="--", lw=0.9, label=f"θd{i + 1}")
        # mathtext: matplotlib draws a combining dot (θ̇) apart from its letter, or not at all
        rate = rf"$\dot{{\theta}}_{{{i + 1}}}$"
        axes[1].plot(t, run.theta_dot()[s, i], color=line.get_color(), label=rate)
    axes[0].set_ylabel("joint angle [rad]")
    axes[1].set_ylabel("joint rate [rad/s]")
    return _finish(run, fig, axes, path, svg, "joints against the reference followed (cf. Figs. 5.3a–5.8a)")


def _mode_axes(run: Run) -> tuple[Any, Any, dict[str, Any]]:
    links = sorted({name.split("_")[0] for name in run.mode_names()})
    fig, axes = plt.subplots(len(links), 1, figsize=(8, 2.6 * len(links) + 0.6), sharex=True, squeeze=False)
    return fig, axes[:, 0], {link: axes[i, 0] for i, link in enumerate(links)}


def fig_modes(run: Run, path: Path, svg: bool) -> list[Path]:
    s = _decimate(run.t.size)
    fig, axes, by_link = _mode_axes(run)
    est = run.data.state_estimate
    for j, name in enumerate(run.mode_names()):
        ax = by_link[name.split("_")[0]]
        (line,) = ax.plot(run.t[s], run.data.true_state.position[s, run.n + j], label=name.split("_")[1])
        if est is not None:
            se = _decimate(est.t.size)
            ax.plot(
                est.t[se],
                est.position[se, est.column(name)],
                color=line.get_color(),
                ls="--",
                lw=0.9,
                label=f"{name.split('_')[1]} estimate",
            )
    for link, ax in by_link.items():
        ax.set_ylabel(f"{link} modes {mode_unit(run)}")
    return _finish(run, fig, axes, path, svg, "vibration modes (cf. Figs. 5.3b–5.8b)")


def fig_estimates(run: Run, path: Path, svg: bool) -> list[Path]:
    est = run.data.state_estimate
    assert est is not None
    _, i_true, i_est = np.intersect1d(run.t, est.t, return_indices=True)
    s = _decimate(i_true.size)
    t = run.t[i_true][s]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for j, name in enumerate(run.mode_names()):
        truth = run.data.true_state.position[i_true][s, run.n + j]
        estimate = est.position[i_est][s, est.column(name)]
        # truth wide and pale underneath, the estimate thin and dashed on top: both visible
        (line,) = axes[0].plot(t, truth, lw=3.0, alpha=0.35, label=f"{name} truth")
        axes[0].plot(t, estimate, color=line.get_color(), ls="--", lw=1.0, label=f"{name} estimate")
        axes[1].plot(t, estimate - truth, color=line.get_color(), label=name)
    axes[0].set_ylabel(f"v (wide), $\\hat{{v}}$ (dashed) {mode_unit(run)}")
    axes[1].set_ylabel(f"$\\hat{{v}} - v$ {mode_unit(run)}")
    title = "Kalman estimates of the modes against truth (cf. Fig. 5.9a)"
    return _finish(run, fig, axes, path, svg, title, legend_size=7)


#: spans of two command publishers that overlap by more than this [s] commanded at once
#: (a switch's real-time hand-over overlaps by a period or two, not 50 ms)
AT_ONCE_S = 0.05


def commanded_by(m: dict[str, Any]) -> str:
    """Who commanded the run, from its metrics: the controllers (else nodes) whose command
    spans the recorder kept, "a → b" one after the other, "a + b" at the same time; the
    experiment's controller for a bag without spans."""
    spans = sorted(m.get("commanded_by") or [], key=lambda c: c["from_s"])
    if not spans:
        return str(m["controller"])
    text, end, last = str(spans[0]["controller"]), spans[0]["to_s"], spans[0]["controller"]
    for c in spans[1:]:
        at_once = c["from_s"] < end - AT_ONCE_S
        if c["controller"] != last or at_once:
            text += (" + " if at_once else " → ") + c["controller"]
        end, last = max(end, c["to_s"]), c["controller"]
    return text


def fig_torques(run: Run, path: Path, svg: bool) -> list[Path]:
    ct, tau = run.data.command_t, run.data.command
    s = _decimate(ct.size)
    fig, axes = plt.subplots(run.n, 1, figsize=(8, 2.4 * run.n + 0.6), sharex=True, squeeze=False)
    for i in range(run.n):
        ax = axes[i, 0]
        ax.plot(ct[s], tau[s, i], lw=1.0)
        ax.set_ylabel(f"T{i + 1} [N·m]")
    spans = sorted(run.data.commanders(), key=lambda c: c.t_from)
    if spans:
        who = ", then ".join(
            c.label if i == 0 else f"{c.label} from {c.t_from:.2f} s" for i, c in enumerate(spans)
        )
    else:  # a bag from before the recorder kept the command spans
        then = "".join(f", then {name.rsplit('/', 1)[-1]} from {t:.2f} s" for t, name in run.data.switches())
        who = f"{run.controller}{then}"
    title = f"joint torques commanded by {who} (cf. Fig. 5.9b top)"
    return _finish(run, fig, axes, path, svg, title, legend_size=None)


def model_terms(run: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, f̂ on the state the controller used and f on the true state, ``(k, n)`` each,
    of θ̈ = f + N11 τ (5.64), at up to MAX_PLOT_POINTS instants."""
    assert run.model is not None
    truth = run.data.true_state
    used = run.data.state_estimate if run.state_source == "estimate" else truth
    if used is None:
        raise ReportError(f"{run.data.path}: the controller ran on estimates, but none were recorded")
    _, i_true, i_used = np.intersect1d(truth.t, used.t, return_indices=True)
    pick = np.arange(0, i_true.size, max(1, math.ceil(i_true.size / MAX_PLOT_POINTS)))
    order = [used.column(name) for name in truth.names]
    f_hat, f = [], []
    for a, b in zip(i_true[pick], i_used[pick], strict=True):
        f_hat.append(joint_dynamics(run.model, used.position[b, order], used.velocity[b, order])[0])
        f.append(joint_dynamics(run.model, truth.position[a], truth.velocity[a])[0])
    return truth.t[i_true[pick]], np.array(f_hat), np.array(f)


def fig_model_term(run: Run, path: Path, svg: bool) -> list[Path]:
    t, f_hat, f = model_terms(run)
    fig, axes = plt.subplots(run.n, 1, figsize=(8, 2.4 * run.n + 0.6), sharex=True, squeeze=False)
    where = "the Kalman estimate" if run.state_source == "estimate" else "the true state"
    for i in range(run.n):
        ax = axes[i, 0]
        ax.plot(t, f_hat[:, i], lw=1.2, label=rf"$\hat{{f}}_{{{i + 1}}}$ (on {where})")
        ax.plot(t, f[:, i], ls=":", lw=1.0, color="black", label=f"f{i + 1} (true state)")
        ax.set_ylabel(f"f{i + 1} [rad/s²]")
    title = r"model term f of $\ddot{\theta}$ = f + N11 τ (5.64), cf. Fig. 5.9b bottom"
    return _finish(run, fig, axes, path, svg, title)


def fig_force(run: Run, path: Path, svg: bool) -> list[Path]:
    ct, force = run.data.contact_t, run.data.contact_force
    assert ct is not None
    assert force is not None
    normal = run.contact_normal()
    s = _decimate(ct.size)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(ct[s], (force @ normal)[s], lw=1.0, label="contact force F·η")
    ref_t, ref = run.data.force_reference_t, run.data.force_reference
    if ref is not None and ref_t is not None:
        ax.step(
            ref_t, ref @ normal, where="post", color="black", ls="--", lw=0.9, label="F_d (force_reference)"
        )
    elif run.force_setpoint is not None:
        fd = run.force_setpoint
        ax.axhline(fd, color="black", ls="--", lw=0.9, label=f"F_d = {fd:g} N")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force [N]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title(run, "contact force against F_d (5.55)"))
    _mark_switches(run, [ax])
    return _save(fig, path, svg)


def fig_tip_path(run: Run, path: Path, svg: bool) -> list[Path]:
    et, p = run.data.end_effector_t, run.data.end_effector
    assert et is not None
    assert p is not None
    point = np.asarray(run.contact.get("point", [0.0, 0.0]), dtype=float)
    normal = run.contact_normal()
    tangent = np.array([-normal[1], normal[0]])
    s = _decimate(et.size)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    sc = axes[0].scatter(p[s, 0], p[s, 1], c=et[s], s=3, cmap="viridis")
    span = max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), 0.05)
    ends = np.array([point - span * tangent, point + span * tangent])
    axes[0].plot(ends[:, 0], ends[:, 1], color="gray", lw=3, alpha=0.6, label="surface (5.47)")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].legend(loc="best", fontsize=8)
    fig.colorbar(sc, ax=axes[0], label="t [s]")
    axes[1].plot(et[s], 1e3 * ((p[s] - point) @ normal), lw=1.0)
    axes[1].axhline(0.0, color="gray", lw=2, alpha=0.6)
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("tip penetration (p − p₀)·η [mm]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(_title(run, "tip path and the surface"))
    return _save(fig, path, svg)


def _arm_instants(run: Run, count: int) -> np.ndarray:
    div = run.divergence()
    end = run.t[-1] if div is None else min(run.t[-1], div[0])
    idx = np.searchsorted(run.t, np.linspace(run.t[0], end, count))
    return np.unique(np.clip(idx, 0, run.t.size - 1))


def arm_shapes(run: Run, indices: np.ndarray, scale: float) -> list[np.ndarray]:
    """Points of the deformed arm ``(p, 2)`` [m] at the given samples, modes × ``scale``."""
    assert run.model is not None
    shapes = []
    for k in indices:
        q = run.data.true_state.position[k].copy()
        q[run.n :] *= scale
        shapes.append(run.model.kinematics.link_points(q, 24))
    return shapes


def validity_bound(run: Run) -> ValidityBound:
    """The bound the run's simulator watched (its status values), else the default."""
    for diag in reversed(run.data.diagnostics):
        if diag.name.rsplit("/", 1)[-1] == "simulator" and "validity_bound_tip_slope_rad" in diag.values:
            with contextlib.suppress(ValueError):
                return ValidityBound(
                    float(diag.values["validity_bound_tip_slope_rad"]),
                    float(diag.values["validity_bound_deflection_ratio"]),
                )
    return ValidityBound()


def _physical(run: Run) -> bool:
    """Whether the modal coordinates are deflections (not the book's (5.86) coordinates)."""
    return run.model is not None and run.model.params.physical


def deflection_scale(run: Run, indices: np.ndarray) -> float:
    """A 1-2-5 factor that makes the largest deflection at the instants ~10 % of the arm.

    On a physical arm it only exaggerates (≥ 1), and is 1 in a contact run, whose tip must
    be drawn where it touches. The book's coordinates have no physical scale, so there it
    may shrink too: its pictures show the shape, not the size."""
    assert run.model is not None
    if run.contact:
        return 1.0
    length = float(np.sum(run.model.kinematics.lengths))
    worst = 0.0
    for bent, rigid in zip(arm_shapes(run, indices, 1.0), arm_shapes(run, indices, 0.0), strict=True):
        worst = max(worst, float(np.max(np.linalg.norm(bent - rigid, axis=1))))
    if not math.isfinite(worst) or worst <= 0 or (_physical(run) and worst >= 0.1 * length):
        return 1.0
    raw = 0.1 * length / worst
    exp = 10 ** math.floor(math.log10(raw))
    return float(max(m * exp for m in (1, 2, 5) if m * exp <= raw))


def _arm_axes(run: Run, shapes: list[np.ndarray], scale: float) -> tuple[Any, Any]:
    pts = np.vstack(shapes)
    reach = float(np.sum(run.model.kinematics.lengths)) if run.model else 1.0
    lo = np.minimum(pts.min(axis=0), -0.1 * reach)
    hi = np.maximum(pts.max(axis=0), 0.1 * reach)
    pad = 0.08 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    aspect = float((hi[1] - lo[1]) / (hi[0] - lo[0]))
    fig, ax = plt.subplots(figsize=(6.4, min(max(5.6 * aspect, 2.8), 7.0) + 0.9))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if run.contact:
        point = np.asarray(run.contact.get("point", [0.0, 0.0]), dtype=float)
        normal = run.contact_normal()
        tangent = np.array([-normal[1], normal[0]])
        ends = np.array([point - reach * tangent, point + reach * tangent])
        ax.plot(ends[:, 0], ends[:, 1], color="gray", lw=4, alpha=0.5)
    ax.plot([0], [0], "ks", ms=7)
    notes = [f"deflection ×{scale:g}"] if scale != 1.0 else []
    if not _physical(run):
        notes.append("book coordinates: the shape, not its size")
    ax.set_title(
        _title(run, "deformed arm") + ("\n" + textwrap.fill("; ".join(notes), TITLE_WIDTH) if notes else ""),
        fontsize=10,
    )
    return fig, ax


def fig_arm(run: Run, path: Path, svg: bool, instants: Sequence[float] | None = None) -> list[Path]:
    if instants:
        idx = np.unique(np.clip(np.searchsorted(run.t, np.asarray(instants, dtype=float)), 0, run.t.size - 1))
    else:
        idx = _arm_instants(run, 6)
    scale = deflection_scale(run, idx)
    shapes = arm_shapes(run, idx, scale)
    fig, ax = _arm_axes(run, shapes, scale)
    colours = plt.get_cmap("viridis")(np.linspace(0, 1, len(shapes)))
    for k, pts, colour in zip(idx, shapes, colours, strict=True):
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=2.2, label=f"t = {run.t[k]:.2f} s")
        ax.plot(pts[-1, 0], pts[-1, 1], "o", color=colour, ms=4)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path, svg)


def animate_arm(run: Run, path: Path, frames: int = 80, fps: int = 10) -> Path:
    """A GIF of the deformed arm over the run (``frames`` evenly spaced instants).

    The axes are drawn once and each frame only redraws the arm (blitting), so a frame
    costs milliseconds, not a full figure render."""
    idx = _arm_instants(run, frames)
    scale = deflection_scale(run, idx)
    shapes = arm_shapes(run, idx, scale)
    fig, ax = _arm_axes(run, shapes, scale)
    (line,) = ax.plot([], [], color="tab:blue", lw=2.5, animated=True)
    (tip,) = ax.plot([], [], color="tab:orange", lw=0.8, alpha=0.7, animated=True)
    label = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top", animated=True)
    trail = np.array([s[-1] for s in shapes])
    fig.set_dpi(70)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for i, pts in enumerate(shapes):
        canvas.restore_region(background)
        line.set_data(pts[:, 0], pts[:, 1])
        tip.set_data(trail[: i + 1, 0], trail[: i + 1, 1])
        label.set_text(f"t = {run.t[idx[i]]:.2f} s")
        for artist in (line, tip, label):
            ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        # fast octree: ~1 ms a frame against ~9 ms for the default median cut (RGB)
        images.append(Image.fromarray(rgba[:, :, :3].copy()).quantize(64, Image.Quantize.FASTOCTREE))
    plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
    return path


def run_figures(
    run: Run, out: Path, svg: bool, animate: bool, instants: Sequence[float] | None
) -> list[Path]:
    """Every figure of one run into ``out`` (created); returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    files = fig_joints(run, out / "joints.png", svg)
    files += fig_modes(run, out / "modes.png", svg)
    if run.data.state_estimate is not None:
        files += fig_estimates(run, out / "estimates.png", svg)
    files += fig_torques(run, out / "torques.png", svg)
    if run.model is not None and run.controller in MODEL_BASED:
        files += fig_model_term(run, out / "model_term.png", svg)
    if run.contact and run.data.contact_force is not None:
        files += fig_force(run, out / "force.png", svg)
    if run.contact and run.data.end_effector is not None:
        files += fig_tip_path(run, out / "tip_path.png", svg)
    if run.model is not None:
        files += fig_arm(run, out / "arm.png", svg, instants)
        if animate:
            files.append(animate_arm(run, out / "arm.gif"))
    return files


def preset_labels(presets: Sequence[str]) -> dict[str, str]:
    """A short name per preset for file names and titles: a shipped preset's name, or a
    robot file's stem made file-name safe (``_2``, ``_3``… when two files share a stem)."""
    labels: dict[str, str] = {}
    for preset in presets:
        stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(preset).stem) or "preset"
        label, k = stem, 1
        while label in labels.values():
            k += 1
            label = f"{stem}_{k}"
        labels[preset] = label
    return labels


def overlay_figures(runs: Sequence[Run], out: Path, svg: bool) -> list[Path]:
    """Per preset with two runs or more: joint errors, each link's first mode, torques."""
    files: list[Path] = []
    presets = sorted({r.preset for r in runs})
    labels = preset_labels(presets)
    for preset in presets:
        group = [r for r in runs if r.preset == preset]
        if len(group) < 2:
            continue
        n = group[0].n
        colours = plt.get_cmap("tab10")(np.arange(len(group)) % 10)
        panels = {
            "joint_error": (n, "e{} = θ{} − θd{} [rad]"),
            "first_modes": (n, "link{} mode 1 " + mode_unit(group[0])),
            "torques": (n, "T{} [N·m]"),
        }
        for kind, (rows, ylabel) in panels.items():
            fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows + 0.8), sharex=True, squeeze=False)
            for run, colour in zip(group, colours, strict=True):
                style = LINE_STYLES.get(run.controller, "-")
                label = f"{run.name} ({run.controller})"
                for i in range(rows):
                    ax = axes[i, 0]
                    if kind == "joint_error":
                        s = _decimate(run.t.size)
                        y, t = (run.theta() - run.reference())[s, i], run.t[s]
                    elif kind == "first_modes":
                        s = _decimate(run.t.size)
                        name = f"link{i + 1}_mode1"
                        if name not in run.data.true_state.names:
                            continue
                        y, t = run.data.true_state.position[s, run.data.true_state.column(name)], run.t[s]
                    else:
                        s = _decimate(run.data.command_t.size)
                        y, t = run.data.command[s, i], run.data.command_t[s]
                    ax.plot(t, y, color=colour, ls=style, lw=1.1, label=label if i == 0 else None)
                    ax.set_ylabel(ylabel.format(i + 1, i + 1, i + 1))
                    ax.grid(alpha=0.3)
                    for t_switch, _ in run.data.switches():  # in the run's colour
                        ax.axvline(t_switch, color=colour, lw=0.9, ls="-.", alpha=0.8)
            finite = [r for r in group if r.divergence() is None]
            if kind != "torques" and finite and len(finite) < len(group):
                # a diverged run would set the scale: zoom to the runs that stayed in range
                for i in range(rows):
                    lim = 0.0
                    for r in finite:
                        if kind == "joint_error":
                            lim = max(lim, float(np.max(np.abs(r.theta() - r.reference())[:, i])))
                        elif f"link{i + 1}_mode1" in r.data.true_state.names:
                            col = r.data.true_state.column(f"link{i + 1}_mode1")
                            lim = max(lim, float(np.max(np.abs(r.data.true_state.position[:, col]))))
                    if lim > 0:
                        axes[i, 0].set_ylim(-1.15 * lim, 1.15 * lim)
            axes[-1, 0].set_xlabel("t [s]")
            rows_of_legend = math.ceil(len(group) / 2)
            fig.legend(loc="lower center", ncol=2, fontsize=8, frameon=False)
            axes[0, 0].set_title(f"{labels[preset]}: {kind.replace('_', ' ')}, every run")
            bottom = (0.25 + 0.22 * rows_of_legend) / fig.get_figheight()
            files += _save(fig, out / f"overlay_{labels[preset]}_{kind}.png", svg, bottom)
    return files


# -- the report -----------------------------------------------------------------------


def _fmt(values: Any, digits: int = 3) -> str:
    if values is None:
        return "—"
    if isinstance(values, list | tuple):
        return ", ".join(_fmt(v, digits) for v in values)
    if isinstance(values, float):
        return f"{values:.{digits}g}"
    return str(values)


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def outcome(m: dict[str, Any]) -> str:
    """Diverged, left the small-deflection model, or ran."""
    if m["diverged"]:
        return f"**diverged** at {m['diverged']['t_s']:.2f} s"
    validity = m.get("model_validity")
    if validity and validity["left_at_s"] is not None:
        worst = max(v for v in validity["max_tip_slope_rad"] if v is not None)
        ratio = max(v for v in validity["max_deflection_ratio"] if v is not None)
        return (
            f"**left the model** at {validity['left_at_s']:.2f} s "
            f"(tip slope up to {worst:.2g} rad, w/L up to {ratio:.2g})"
        )
    return "ran"


def metrics_table(all_metrics: Sequence[dict[str, Any]]) -> str:
    """Two Markdown tables: tracking (per joint), then vibration, effort and health."""
    track = [
        _row(
            [
                "run",
                "preset",
                "controller",
                "state",
                "settling 2 % [s]",
                "overshoot [%]",
                "final error [rad]",
                "window [s]",
                "error RMS, window [rad]",
                "IAE [rad·s]",
                "result",
            ]
        )
    ]
    track.append("|" + "---|" * 11)
    other = [
        _row(
            [
                "run",
                "vibration RMS, window [m; book: (5.86) units]",
                "peak τ [N·m]",
                "RMS τ [N·m]",
                "∫τ² dt [N²·m²·s]",
                "mode estimate error",
                "contact force (window)",
                "missed periods / watchdog trips",
            ]
        )
    ]
    other.append("|" + "---|" * 8)
    for m in all_metrics:
        j, tq, d, est, force = m["joints"], m["torque"], m["diagnostics"], m["estimation"], m["force"]
        result = outcome(m)
        force_txt = "—"
        fw = m["windows"]["force_s"]
        over = f" over {fw[0]:.3g}–{fw[1]:.3g} s" if fw else ""
        if force and force["error_N"] is None:
            force_txt = (
                f"{force['mean_last_2s_N']:.4g} ± {force['std_last_2s_N']:.2g} N{over} (F_d not recorded)"
            )
        elif force:
            force_txt = (
                f"{force['mean_last_2s_N']:.4g} ± {force['std_last_2s_N']:.2g} N{over} "
                f"(F_d {force['setpoint_N']:g} N, {force['error_percent']:+.2g} %)"
            )
        sw = m["windows"]["steady_s"]
        track.append(
            _row(
                [
                    m["name"],
                    m["preset"],
                    commanded_by(m),
                    m["state_source"],
                    _fmt(j["settling_time_s"]),
                    _fmt(j["overshoot_percent"], 2),
                    _fmt(j["final_error_rad"], 2),
                    f"{sw[0]:.3g}–{sw[1]:.3g}",
                    _fmt(j["steady_state_error_rms_rad"], 2),
                    _fmt(j["iae_rad_s"]),
                    result,
                ]
            )
        )
        other.append(
            _row(
                [
                    m["name"],
                    _fmt(m["vibration"]["rms_last_5s"], 2),
                    _fmt(tq["peak_Nm"]),
                    _fmt(tq["rms_Nm"]),
                    _fmt(tq["control_energy_N2m2s"]),
                    _fmt(est["mode_relative_rms_error"], 2) if est else "—",
                    force_txt,
                    f"{_fmt(d['missed_periods'])} / {_fmt(d['watchdog_trips'])}",
                ]
            )
        )
    return "\n".join(track) + "\n\n" + "\n".join(other)


def _joint_list(runs: Sequence[Run]) -> str:
    n = max((r.n for r in runs), default=0)
    names = [f"joint {i + 1}" for i in range(n)]
    return ", ".join(names) if n <= 3 else f"joint 1 … joint {n}"


def write_index(
    runs: Sequence[Run], all_metrics: Sequence[dict[str, Any]], figures: dict[str, list[Path]], out: Path
) -> Path:
    lines = [
        "# flexlink report",
        "",
        f"From {len(runs)} bag(s), written by `scripts/report.py` on "
        f"{_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}. Metrics: `metrics.json`.",
        "",
        f"Joint metrics are per joint ({_joint_list(runs)}) against the reference the controller "
        "followed (the set-point, or the move or trajectory to it), on the true state; settling "
        "is into a 2 % band of the step; vibration is the RMS of each mode (link 1's, then "
        "link 2's, …), in metres of tip deflection (the book's arm: its (5.86) units). Windowed "
        f"metrics use the last {LAST_WINDOW_S:g} s of a run (the contact force the last "
        f"{FORCE_WINDOW_S:g} s), or the whole run when it is shorter: each run's window is in "
        "the tables. The mode estimate error is ‖v̂ − v‖/‖v‖ (RMS) over "
        f"t ≥ {ESTIMATE_FROM_S:g} s (from the start on a run shorter than {2 * ESTIMATE_FROM_S:g} s). "
        "Live controller switches are marked on "
        "every time plot (→ the node that took over). The controller column names who "
        "actually commanded the arm, from the publisher of each command (a → b: one after "
        "the other; a + b: at the same time).",
        "",
        metrics_table(all_metrics),
        "",
    ]
    if figures.get("overlay"):
        lines += ["## Every run together", ""]
        lines += [
            f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figures["overlay"] if p.suffix == ".png"
        ]
        lines.append("")
    for run, m in zip(runs, all_metrics, strict=True):
        lines += [f"## {run.name}", ""]
        if run.description:
            lines += [run.description, ""]
        lines += [f"Bag `{run.data.path}`; {run.preset}, {run.controller} on the {run.state_source}."]
        spans = m["commanded_by"]
        if spans:
            lines += ["", "Commanded by (the recorder's record of each command's publisher):", ""]
            lines += [
                f"- {c['controller']} (`{c['node']}`{_gid_text(c.get('gid', ''))}): "
                f"{c['from_s']:.3f}–{c['to_s']:.3f} s, {c['commands']} commands"
                for c in spans
            ]
            for name, gids in (m.get("names_changed_hands") or {}).items():
                lines += [
                    "",
                    f"**The name `{name}` changed hands**: {len(gids)} publishers commanded under it "
                    f"(GIDs {', '.join(f'`{g}`' for g in gids)}): a restarted node, or another "
                    "process that took the name (names are not authenticated: docs/security.md).",
                ]
        if run.data.starts_late:
            lines += [
                "",
                f"**Recorded from t = {run.data.recorded_from_s:.3f} s**: the bag holds no earlier "
                "step (its recorder matched late). Times are the run's own; the step response "
                "is measured from the first recorded state.",
            ]
        if run.data.skipped:
            lines += ["", "**Left out**: messages the reader could not use (docs/reliability.md):", ""]
            lines += [f"- {k.text()}" for k in run.data.skipped]
        if m["diverged"]:
            lines += ["", f"**Diverged** at t = {m['diverged']['t_s']:.2f} s: {m['diverged']['reason']}."]
        elif outcome(m) != "ran":
            lines += [
                "",
                f"{outcome(m)}: beyond the small-deflection bound (tip slope "
                f"{m['model_validity']['bound']['max_tip_slope_rad']:g} rad, w/L "
                f"{m['model_validity']['bound']['max_deflection_ratio']:g}) the assumed-modes model "
                "no longer describes a real arm (docs/model_validity.md).",
            ]
        lines.append("")
        for p in figures.get(run.name, []):
            if p.suffix in (".png", ".gif"):
                lines.append(f"![{p.stem}]({p.relative_to(out).as_posix()})")
        lines.append("")
    path = out / "index.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}_{seen[name]}")
    return out


def report(
    bags: Sequence[Path],
    out: Path,
    svg: bool = False,
    animate: bool = True,
    preset: str | None = None,
    setpoint: Sequence[float] | None = None,
    instants: Sequence[float] | None = None,
    log: Any = print,
    draw: bool = True,
) -> dict[str, Any]:
    """Read every bag, write the figures (unless not ``draw``), ``metrics.json`` and
    ``index.md``; returns the metrics."""
    runs = [describe(read_run(b), preset, setpoint) for b in bags]
    for run, name in zip(runs, _unique([r.name for r in runs]), strict=True):
        run.name = name
    out.mkdir(parents=True, exist_ok=True)
    all_metrics = [compute_metrics(r) for r in runs]
    figures: dict[str, list[Path]] = {}
    for run in runs:
        if run.data.starts_late:
            log(f"report: {run.name}: recorded from t = {run.data.recorded_from_s:.3f} s (the run's time)")
        for skipped in run.data.skipped:
            log(f"report: {run.name}: {skipped.text()}")
        if draw:
            log(f"report: {run.name}: figures")
            figures[run.name] = run_figures(run, out / run.name, svg, animate, instants)
    if draw:
        figures["overlay"] = overlay_figures(runs, out, svg)
    doc = {"generated_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"), "runs": all_metrics}
    (out / "metrics.json").write_text(json.dumps(doc, indent=2), encoding="utf-8")
    write_index(runs, all_metrics, figures, out)
    return doc
