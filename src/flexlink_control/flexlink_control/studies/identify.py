"""An arm identified from its bags: the recording read from a bag, the fit, and what it
writes (a fitted robot file, the estimates as JSON and markdown, the figures).

The fit itself is :mod:`flexlink_sim.simulation.identification` (pure); the bag is read
by :mod:`flexlink_msgs_py.bag.measurements`. The gauges' positions come from the bag's
experiment (the simulator's ``gauge_links`` and ``gauge_positions``), else each link's
base, unless given.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from flexlink_msgs_py.bag.measurements import Measurements, read_measurements
from flexlink_sim.model.params import PresetError, RobotParams, load_preset, preset_mapping
from flexlink_sim.simulation.identification import (
    Identification,
    IdentificationError,
    Recording,
    Validation,
    estimates_table,
    identify,
    validate,
)

__all__ = ["IdentifyRun", "fitted_robot_text", "recording_of", "run", "write"]


def recording_of(
    m: Measurements,
    params: RobotParams,
    gauges: Sequence[tuple[int, float]] | None = None,
    strain: bool = True,
) -> Recording:
    """The fit's recording of a bag's measurements on the arm ``params``; ``gauges``
    (link, abscissa [m]) default to the experiment's, else each link's base; ``strain``
    False leaves the strain out (a fit on the joints alone).

    Raises:
        IdentificationError: the bag's gauges or joints do not fit the arm.
    """
    if gauges is None:
        sim = m.experiment.get("simulator", {}) if isinstance(m.experiment.get("simulator"), dict) else {}
        links = [int(i) for i in sim.get("gauge_links", range(params.n_links))]
        positions = [float(x) for x in sim.get("gauge_positions", [0.0] * len(links))]
        if len(links) != len(positions):
            raise IdentificationError(
                f"{m.path}: the experiment's gauge_links and gauge_positions differ in length"
            )
        gauges = list(zip(links, positions, strict=True))
    if m.strain is not None and m.strain.shape[1] != len(gauges):
        raise IdentificationError(
            f"{m.path}: {m.strain.shape[1]} gauges in the bag ({', '.join(m.gauge_names)}), "
            f"{len(gauges)} given"
        )
    if m.n_joints != params.n_links:
        raise IdentificationError(
            f"{m.path}: {m.n_joints} joints in the bag, {params.n_links} in {params.name}"
        )
    if m.strain is None or not strain:
        return Recording(m.t, m.position, m.velocity, m.effort)
    return Recording(m.t, m.position, m.velocity, m.effort, m.strain, tuple(gauges))


@dataclass(frozen=True)
class IdentifyRun:
    """A fit and its cross-validations, with where the start came from."""

    bag: Path
    start_source: str
    start: RobotParams
    result: Identification
    validations: tuple[tuple[Path, Validation, Validation], ...]  # (bag, fitted, start)


def run(
    bag: Path,
    start: str | None,
    free: Sequence[str],
    validation_bags: Sequence[Path] = (),
    max_evaluations: int = 40,
    strain: bool = True,
) -> IdentifyRun:
    """Fit ``free`` from ``bag`` starting at the robot ``start`` (a preset or a robot file;
    default the bag's experiment's preset) and cross-validate the fitted arm, and the
    start, on ``validation_bags``; ``strain`` False fits (and validates) on the joints alone.

    Raises:
        flexlink_msgs_py.bag.reader.BagError: a bag cannot be read or lacks the topics
            (joint_states with effort).
        IdentificationError: the request or the recording cannot give a fit.
        UnidentifiableError, NotConvergedError: see :func:`flexlink_sim.simulation.identification.identify`.
    """
    m = read_measurements(bag)
    source = start or str(m.experiment.get("preset", ""))
    if not source:
        raise IdentificationError(f"{bag}: the bag names no robot: give --start")
    try:
        params = load_preset(source)
        _, source = preset_mapping(source)
    except PresetError as exc:
        raise IdentificationError(f"--start: {exc}") from None
    result = identify(recording_of(m, params, strain=strain), params, free, max_evaluations=max_evaluations)
    validations = []
    for other in validation_bags:
        rec = recording_of(read_measurements(other), params, strain=strain)
        validations.append((other, validate(rec, result.params), validate(rec, params)))
    return IdentifyRun(bag, source, params, result, tuple(validations))


def fitted_robot_text(run: IdentifyRun) -> str:
    """The start's robot file with the fitted values: a file the suite takes
    (``experiment.preset``, or a node's ``--params-file``)."""
    mapping, _ = preset_mapping(run.start_source)
    fitted = run.result.params
    keys = {e.name.split("[")[0] for e in run.result.estimates}
    if "link_flexural_rigidity" in keys:
        mapping["link_flexural_rigidity"] = [float(link.flexural_rigidity or 0.0) for link in fitted.links]
    if "modal_damping_ratio" in keys:
        mapping["modal_damping_ratio"] = [float(link.damping_ratio) for link in fitted.links]
    if "hub_inertia" in keys:
        mapping["hub_inertia"] = [float(j) for j in fitted.hub_inertia]
    if "payload_mass" in keys:
        mapping["payload_mass"] = float(fitted.payload_mass)
    mapping["name"] = f"{run.start.name}_fitted"
    mapping["description"] = f"{run.start.name} with {', '.join(sorted(keys))} fitted from {run.bag.name}"
    lines = [
        f"# Fitted by flexlink-identify from {run.bag} (start: {run.start_source}).",
        "# Estimate ± standard error (from the Jacobian and the residual):",
    ]
    for row in estimates_table(run.result):
        lines.append(
            f"#   {row['name']} = {row['value']:.6g} ± {row['standard_error']:.2g} {row['units']}".rstrip()
        )
    body = yaml.safe_dump({"/**": {"ros__parameters": {"robot": mapping}}}, sort_keys=False, width=100)
    return "\n".join(lines) + "\n" + str(body)


def _summary(run: IdentifyRun) -> dict[str, Any]:
    r = run.result
    return {
        "bag": str(run.bag),
        "start": run.start_source,
        "estimates": estimates_table(r),
        "free": [e.name for e in r.estimates],
        "correlation": r.correlation.tolist(),
        "initial_theta": r.initial_theta.tolist(),
        "initial_theta_dot": r.initial_theta_dot.tolist(),
        "channels": list(r.channels),
        "noise_floor": r.noise.tolist(),
        "rms_start": r.rms_start.tolist(),
        "rms": r.rms.tolist(),
        "condition": r.condition,
        "rollouts": r.rollouts,
        "evaluations": r.evaluations,
        "jacobians": r.jacobians,
        "wall_s": r.wall_s,
        "message": r.message,
        "validation": [
            {
                "bag": str(bag),
                "rms_fitted": fitted.rms.tolist(),
                "rms_start": start.rms.tolist(),
                "noise_floor": fitted.noise.tolist(),
            }
            for bag, fitted, start in run.validations
        ],
    }


def _markdown(run: IdentifyRun) -> str:
    r = run.result
    out = [
        f"# {run.start.name} identified from `{run.bag}`",
        "",
        f"Start: `{run.start_source}`. {r.rollouts} simulations of the bag ({r.evaluations} residuals, "
        f"{r.jacobians} Jacobians), {r.wall_s:.1f} s; the scaled Jacobian's condition number at the start "
        f"{r.condition:.3g}. The optimiser: {r.message}",
        "",
        "| parameter | start | estimate | standard error | units |",
        "|---|---|---|---|---|",
    ]
    for row in estimates_table(r):
        out.append(
            f"| {row['name']} | {row['start']:.6g} | {row['value']:.6g} "
            f"| {row['standard_error']:.2g} | {row['units']} |"
        )
    names = [e.name for e in r.estimates]
    out += [
        "",
        "Correlation of the estimates:",
        "",
        "| | " + " | ".join(names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for name, row in zip(names, r.correlation, strict=True):
        out.append(f"| {name} | " + " | ".join(f"{v:+.3f}" for v in row) + " |")
    out += [
        "",
        "Output error per channel (RMS, the channel's units) against its noise floor (σ from the "
        "measurement's fourth differences):",
        "",
        "| channel | noise floor σ | start RMS | fitted RMS | fitted / σ |",
        "|---|---|---|---|---|",
    ]
    for c, name in enumerate(r.channels):
        out.append(
            f"| {name} | {r.noise[c]:.3g} | {r.rms_start[c]:.3g} | {r.rms[c]:.3g} "
            f"| {r.rms[c] / r.noise[c]:.2f} |"
        )
    for bag, fitted, start in run.validations:
        out += [
            "",
            f"Cross-validation on `{bag}` (its initial joint state fitted, nothing else), RMS / σ:",
            "",
            "| channel | fitted | start |",
            "|---|---|---|",
        ]
        for c, name in enumerate(fitted.channels):
            out.append(f"| {name} | {fitted.ratio[c]:.2f} | {start.ratio[c]:.2f} |")
    return "\n".join(out) + "\n"


def _figure(
    path: Path,
    title: str,
    t: np.ndarray,
    names: Sequence[str],
    measured: np.ndarray,
    curves: dict[str, np.ndarray],
    noise: np.ndarray,
) -> None:
    """Per channel: the measurement with each simulated curve (left), and the first
    curve's residual in units of the channel's noise floor (right: white noise of RMS
    ~1 is a model that explains all but the noise)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(names), 2, figsize=(12, 1.6 * len(names) + 0.8), sharex=True, squeeze=False, width_ratios=(3, 2)
    )
    units = {"theta": "rad", "theta_dot": "rad/s", "strain": "1/m"}
    first = next(iter(curves))
    for c, name in enumerate(names):
        ax, res = axes[c]
        ax.plot(t, measured[:, c], color="0.55", lw=1.8, label="measured")
        for label, y in curves.items():
            ax.plot(t, y[:, c], lw=0.9, label=label)
        kind = name.rstrip("0123456789")
        ax.set_ylabel(f"{name} [{units.get(kind, '')}]", fontsize=8)
        r = (measured[:, c] - curves[first][:, c]) / noise[c]
        res.plot(t, r, lw=0.4, color="C0")
        rms = float(np.sqrt(np.nanmean(r**2)))
        res.set_ylabel(f"residual / σ (RMS {rms:.2f})", fontsize=8)
        for a in (ax, res):
            a.tick_params(labelsize=7)
            a.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper right", ncol=1 + len(curves))
    axes[0, 1].set_title(f"measured − {first}", fontsize=8)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write(run: IdentifyRun, out: Path, figures: bool = True) -> dict[str, Path]:
    """Write the fitted robot file, ``identification.json``, ``identification.md`` and
    (``figures``) the measured-against-simulated figures into ``out``; returns them by kind.

    Raises:
        IdentificationError: the fitted file does not load back (a bug: it is checked).
    """
    out.mkdir(parents=True, exist_ok=True)
    robot = out / f"{run.start.name}_fitted.yaml"
    robot.write_text(fitted_robot_text(run), encoding="utf-8")
    try:
        load_preset(robot)
    except PresetError as exc:  # pragma: no cover - the fit clips to the valid ranges
        raise IdentificationError(f"the fitted robot file does not load: {exc}") from None
    files = {"robot": robot, "json": out / "identification.json", "markdown": out / "identification.md"}
    files["json"].write_text(json.dumps(_summary(run), indent=2) + "\n", encoding="utf-8")
    files["markdown"].write_text(_markdown(run), encoding="utf-8")
    if figures:
        r = run.result
        files["fit"] = out / "fit.png"
        _figure(
            files["fit"],
            f"{run.bag.name}: measured and fitted model",
            r.t,
            r.channels,
            r.measured,
            {"fitted": r.simulated},
            r.noise,
        )
        for i, (bag, fitted, start) in enumerate(run.validations, start=1):
            files[f"validation{i}"] = out / f"validation{i}.png"
            _figure(
                files[f"validation{i}"],
                f"{bag.name}: cross-validation",
                fitted.t,
                fitted.channels,
                fitted.measured,
                {"fitted": fitted.simulated, "start": start.simulated},
                fitted.noise,
            )
    return files
