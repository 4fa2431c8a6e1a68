"""``python -m flexlink_sim info``: summary of a robot preset (text or JSON)."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from typing import Any

import numpy as np

from .model import ArmModel, NonPhysicalModelWarning, build_model
from .modes import ModeShapeError
from .params import PRESETS, PresetError, load_preset

__all__ = ["main", "summary"]


def summary(model: ArmModel, preset: str) -> dict[str, Any]:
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
        "modal_frequencies_hz": model.link_frequencies_hz(),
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
        zip(info["mode_eigenvalues_beta_L"], info["modal_frequencies_hz"], strict=True)
    ):
        lam_s = ", ".join(f"{x:.5f}" for x in lam)
        f_s = ", ".join(f"{x:.4g}" for x in f)
        print(f"link {i + 1}            βL = [{lam_s}], f = [{f_s}] Hz")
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
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)  # reported in 'warnings'
            model = build_model(load_preset(args.preset))
    except (PresetError, ModeShapeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    info = summary(model, args.preset)
    if args.json:
        json.dump(info, sys.stdout, indent=2)
        print()
    else:
        _print_text(info)
    return 0


if __name__ == "__main__":
    sys.exit(main())
