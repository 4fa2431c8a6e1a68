"""The layering of the packages is import-linter's contracts (pyproject.toml), and they hold."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTRACTS = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]


def _forbidden(source: str) -> set[str]:
    """What the forbidden contracts keep ``source`` (or a package above it) from importing."""
    out: set[str] = set()
    for c in CONTRACTS["contracts"]:
        if c["type"] == "forbidden" and any(
            source == s or source.startswith(s + ".") for s in c["source_modules"]
        ):
            out |= set(c["forbidden_modules"])
    return out


def test_the_design_rules_are_contracts():
    # the pure core imports no rclpy
    for core in (
        "flexlink_sim.model",
        "flexlink_sim.compiled",
        "flexlink_sim.simulation",
        "flexlink_estimation.kalman",
        "flexlink_control.laws",
        "flexlink_control.reference",
    ):
        assert "rclpy" in _forbidden(core), core
    # laws import no node code
    assert {"flexlink_control.node", "flexlink_sim.node", "flexlink_estimation.node"} <= _forbidden(
        "flexlink_control.laws"
    )
    # flexlink_msgs_py imports no other flexlink package
    assert {"flexlink_sim", "flexlink_estimation", "flexlink_control"} <= _forbidden("flexlink_msgs_py.bag")
    # studies are not imported by nodes
    for node in ("flexlink_sim.node", "flexlink_estimation.node", "flexlink_control.node"):
        assert "flexlink_control.studies" in _forbidden(node), node
    assert CONTRACTS["include_external_packages"] is True  # else rclpy is not seen


def test_every_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run(
        [str(lint), "--config", str(ROOT / "pyproject.toml")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert f"Contracts: {len(CONTRACTS['contracts'])} kept, 0 broken." in out.stdout
