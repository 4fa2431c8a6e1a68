"""``python -m flexlink_sim info``: summary of a robot preset (text or JSON), with the
assembled arm's modes: joints locked, joints free, and joints locked while joint 1 spins
(``--spin-rate``), at the configuration ``--joint-angles`` (:mod:`flexlink_sim.model.modal`).
``--modes-per-link`` overrides the robot file's mode count (one value for every link, or
one per link): how the figures converge as the model gets more modes."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import warnings
from typing import Any

import numpy as np

from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.modal import ModalAnalysisError, ModalResult, free_joint_modes, locked_joint_modes
from flexlink_sim.model.modes import ModeShapeError
from flexlink_sim.model.params import MAX_MODES_PER_LINK, PRESETS, PresetError, RobotParams, load_preset

__all__ = ["main", "summary", "with_modes"]


def with_modes(params: RobotParams, modes: list[int]) -> RobotParams:
    """``params`` with ``modes`` assumed modes per link: one value for every link, or one
    per link.

    Raises:
        PresetError: a count is not in 1 … MAX_MODES_PER_LINK, or there are neither 1 nor n.
    """
    n = params.n_links
    if len(modes) not in (1, n):
        raise PresetError(f"--modes-per-link: one value or {n} (one per link), got {len(modes)}")
    counts = modes * n if len(modes) == 1 else modes
    if not all(1 <= k <= MAX_MODES_PER_LINK for k in counts):
        raise PresetError(f"--modes-per-link: each count must be in 1 … {MAX_MODES_PER_LINK}, got {modes}")
    links = tuple(dataclasses.replace(link, n_modes=k) for link, k in zip(params.links, counts, strict=True))
    return dataclasses.replace(params, links=links)


def _modes(analysis: Any) -> dict[str, Any]:
    try:
        result: ModalResult = analysis()
    except ModalAnalysisError as exc:
        return {"error": str(exc)}
    return result.to_json()


def assembled_modes(
    model: ArmModel, theta: list[float] | None = None, spin_rate: float = 0.0
) -> dict[str, Any]:
    """The arm's own modes at joint angles ``theta`` [rad] (default 0): ``joints_locked``,
    ``joints_free`` and ``joints_locked_spinning`` (joint 1 at ``spin_rate`` rad/s); each
    with ``frequencies_hz``, ``damping_ratios``, ``unstable_growth_rates_1_s`` and
    ``stable``, or ``error`` when there is no steady state to linearise about."""
    th = [0.0] * model.n_links if theta is None else [float(t) for t in theta]
    return {
        "joint_angles_rad": th,
        "joints_locked": _modes(lambda: locked_joint_modes(model, np.array(th))),
        "joints_free": _modes(lambda: free_joint_modes(model, np.array(th))),
        "joints_locked_spinning": _modes(lambda: locked_joint_modes(model, np.array(th), spin_rate)),
    }


def summary(
    model: ArmModel, preset: str, theta: list[float] | None = None, spin_rate: float = 0.0
) -> dict[str, Any]:
    """JSON-ready description of a model (the keys ``info --json`` prints)."""
    p = model.params
    eig = np.linalg.eigvalsh(model.mass_matrix(np.zeros(model.n_coordinates)))
    return {
        "preset": preset,
        "name": p.name,
        "description": p.description,
        "model": p.model,
        "n_links": p.n_links,
        "modes_per_link": list(p.modes_per_link),
        "n_coordinates": p.n_coordinates,
        "link_lengths_m": [link.length for link in p.links],
        "mode_shapes": p.mode_shapes,
        "mode_eigenvalues_beta_L": [[float(x) for x in s.lambdas] for s in model.shapes],
        "tip_load_ratios": [{"mass": s.tip_mass_ratio, "inertia": s.tip_inertia_ratio} for s in model.shapes],
        "link_frequencies_hz": model.link_frequencies_hz(),
        "link_damping_ratios": [link.damping_ratio for link in p.links],
        "geometric_stiffness": p.geometric_stiffness,
        "assembled_modes": assembled_modes(model, theta, spin_rate),
        "mass_matrix_eigenvalues": [float(e) for e in eig],
        "positive_definite": bool(eig[0] > 0.0),
        "gravity_m_s2": p.gravity,
        "warnings": list(model.warnings),
    }


def _print_text(info: dict[str, Any]) -> None:
    print(f"preset            {info['preset']} ({info['name']}: {info['description']})")
    print(f"model             {info['model']}, {info['n_links']} links, modes {info['modes_per_link']}")
    print(f"link lengths [m]  {info['link_lengths_m']}")
    print(f"mode shapes       {info['mode_shapes']}")
    for i, (lam, f) in enumerate(
        zip(info["mode_eigenvalues_beta_L"], info["link_frequencies_hz"], strict=True)
    ):
        lam_s = ", ".join(f"{x:.5f}" for x in lam)
        f_s = ", ".join(f"{x:.4g}" for x in f)
        zeta = info["link_damping_ratios"][i]
        print(f"link {i + 1}            βL = [{lam_s}], f = [{f_s}] Hz alone (clamped), ζ {zeta:.3g}")
    print(f"geometric stiff.  {'on' if info['geometric_stiffness'] else 'off'}")
    arm = info["assembled_modes"]
    angles = ", ".join(f"{t:.4g}" for t in arm["joint_angles_rad"])
    for key, label in (
        ("joints_locked", "joints locked"),
        ("joints_free", "joints free"),
        ("joints_locked_spinning", "joint 1 spinning"),
    ):
        r = arm[key]
        if "error" in r:
            print(f"{label:<18}at θ = [{angles}]: {r['error']}")
            continue
        modes = ", ".join(
            f"{f:.4g} Hz (ζ {z * 100:.3g} %)"
            for f, z in zip(r["frequencies_hz"], r["damping_ratios"], strict=True)
        )
        spin = f", Ω = {r['spin_rate_rad_s']:.4g} rad/s" if key == "joints_locked_spinning" else ""
        unstable = ""
        if r["unstable_growth_rates_1_s"]:
            unstable = "; UNSTABLE, growth " + ", ".join(f"{g:.3g}/s" for g in r["unstable_growth_rates_1_s"])
        print(f"{label:<18}at θ = [{angles}]{spin}: {modes}{unstable}")
    eig = ", ".join(f"{e:.4g}" for e in info["mass_matrix_eigenvalues"])
    print(f"eig M(0)          [{eig}]  positive definite: {info['positive_definite']}")
    for w in info["warnings"]:
        print(f"warning           {w}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m flexlink_sim info", description=__doc__)
    parser.add_argument(
        "--preset", default="deluca", help=f"shipped preset ({', '.join(PRESETS)}) or a YAML file path"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--spin-rate",
        type=float,
        default=0.0,
        metavar="OMEGA",
        help="rate of joint 1 [rad/s] for the spinning analysis (other joints locked; default 0)",
    )
    parser.add_argument(
        "--joint-angles",
        default=None,
        metavar="T1,T2,…",
        help="joint angles [rad] of the configuration the modes are about (default all 0)",
    )
    parser.add_argument(
        "--modes-per-link",
        default=None,
        metavar="K[,K2,…]",
        help=f"assumed modes per link instead of the file's: one count for every link, or one per link "
        f"(1 … {MAX_MODES_PER_LINK})",
    )
    args = parser.parse_args(argv)
    modes = None
    if args.modes_per_link is not None:
        try:
            modes = [int(k) for k in args.modes_per_link.split(",")]
        except ValueError:
            parser.error(f"--modes-per-link: not a comma-separated list of integers: {args.modes_per_link!r}")
    if not math.isfinite(args.spin_rate):
        parser.error(f"--spin-rate must be finite, got {args.spin_rate}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)  # reported in 'warnings'
            params = load_preset(args.preset)
            model = build_model(params if modes is None else with_modes(params, modes))
    except (PresetError, ModeShapeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    theta = None
    if args.joint_angles is not None:
        try:
            theta = [float(t) for t in args.joint_angles.split(",")]
        except ValueError:
            parser.error(f"--joint-angles: not a comma-separated list of numbers: {args.joint_angles!r}")
        if len(theta) != model.n_links or not all(math.isfinite(t) for t in theta):
            parser.error(f"--joint-angles needs {model.n_links} finite values, got {args.joint_angles!r}")
    info = summary(model, args.preset, theta, args.spin_rate)
    if args.json:
        json.dump(info, sys.stdout, indent=2)
        print()
    else:
        _print_text(info)
    return 0


if __name__ == "__main__":
    sys.exit(main())
