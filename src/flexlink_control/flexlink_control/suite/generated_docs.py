"""The docs generated from the code: ``docs/parameters.md`` (every node's parameter
table) and ``docs/architecture.md`` (the packages' tree and the layering contracts).

``scripts/docs.py`` writes both; ``tests/test_docs.py`` fails when a file and the code
disagree.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

from flexlink_control.laws import plugins
from flexlink_control.suite.registry import NODES, ControllerInfo
from flexlink_msgs_py.parameters.table import markdown
from flexlink_sim.model.params import robot_keys

__all__ = ["PACKAGES", "architecture_markdown", "parameters_markdown"]

#: the four packages, bottom first
PACKAGES = ("flexlink_msgs_py", "flexlink_sim", "flexlink_estimation", "flexlink_control")

_HEADER = """# Parameters of every node

Generated from each node's parameter table by `scripts/docs.py`; do not edit by hand.
Each row is declared once, with this type, default, units and constraint; the node
validates every value with it at start (a bad one is a one-line error, exit 2) and on
every `ros2 param set` (refused with the reason, never applied). "at run time" marks the
parameters that may be set while the node runs; the others are read-only. `n` is the
arm's number of joints, `modes` its number of modal coordinates (from the preset).
Every node also has ROS's own `use_sim_time`. `ros2 param describe` shows the same
description and constraint.

"""


_ROBOT = """
## `robot.*`: the robot (every node with a `preset`)

The simulator, the estimator and the controllers take their robot from `preset` or from
these parameters, given as a robot file's `robot:` block with `--params-file` (the
layout of the shipped presets); both at once is an error. Whichever way, the node
declares the robot's keys read-only under `robot.` (`ros2 param dump` gives the robot
file back). Keys marked per link or per joint have one entry each.

A robot file, an experiment and a sweep are read as a node reads its `--params-file`
(`rcl_yaml_param_parser`; `flexlink_msgs_py.yaml_files`): an unquoted `2.0e0`, `1e5`,
`-.5`, `0x1F`, `017` (octal) or `inf` is a number, `y`/`yes`/`on` and `n`/`no`/`off`
are bools, and `1_000`, `1:20`, `~` and `1e400` are text, so the loader and the nodes
never disagree about a value (plain YAML 1.1 reads several of these the other way).

| name | meaning |
|---|---|
"""


def parameters_markdown() -> str:
    """The whole file: one section per node, in the suite's start order, then the robot."""
    rows = "".join(f"| `robot.{k}` | {v} |\n" for k, v in robot_keys().items())
    own = plugins.builtin()  # an installed plugin documents itself
    tables = (i.table for i in NODES.values() if not isinstance(i, ControllerInfo) or i.name in own)
    return _HEADER + markdown(tables) + _ROBOT + rows


_ARCHITECTURE = """# Architecture

Generated from the source tree and `pyproject.toml` by `scripts/docs.py`; do not edit by
hand. Four packages, each an `ament_python` package under `src/`, each cut into
subpackages that say what they hold. The first paragraph of every module's docstring is
its entry below.

"""

_CONTRACTS = """
## The layering, checked

`lint-imports` (import-linter, run by `scripts/test.sh`) holds these contracts on every
import, direct or through a chain of others; a test fails when one breaks.

"""


def _summary(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return " ".join(doc.split("\n\n")[0].split())


def architecture_markdown(root: Path) -> str:
    """``docs/architecture.md`` of the repository at ``root``."""
    out = [_ARCHITECTURE]
    for package in PACKAGES:
        top = root / "src" / package / package
        out.append(f"## `{package}`\n\n{_summary(top / '__init__.py')}\n\n")
        out.append("| module | what it holds |\n|---|---|\n")
        groups = [top, *sorted(d for d in top.iterdir() if (d / "__init__.py").exists())]
        for group in groups:
            prefix = "" if group == top else f"{group.name}."
            if group != top:
                out.append(f"| **`{package}.{group.name}`** | {_summary(group / '__init__.py')} |\n")
            for module in sorted(group.glob("*.py")):
                if module.name == "__init__.py":
                    continue
                name = f"{prefix}{module.stem}"
                out.append(f"| `{name}` | {_summary(module)} |\n")
        out.append("\n")
    config = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    out.append(_CONTRACTS)
    for contract in config["contracts"]:
        out.append(f"- **{contract['name']}** ({contract['type']}): ")
        if contract["type"] == "forbidden":
            sources = ", ".join(f"`{m}`" for m in contract["source_modules"])
            banned = ", ".join(f"`{m}`" for m in contract["forbidden_modules"])
            out.append(f"{sources} may not import {banned}.\n")
        else:
            within = f" inside `{contract['containers'][0]}`" if "containers" in contract else ""
            out.append(f"top to bottom{within}: " + " → ".join(f"`{m}`" for m in contract["layers"]))
            out.append("; a layer imports only the layers below it.\n")
    return "".join(out)
