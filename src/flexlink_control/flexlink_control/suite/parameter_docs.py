"""``docs/parameters.md``, generated from every node's parameter table (pure).

``scripts/docs.py`` writes it; ``tests/test_docs.py`` fails when the file and the tables
disagree, so the documented parameters are the declared ones.
"""

from __future__ import annotations

from flexlink_control.laws import plugins
from flexlink_control.suite.registry import NODES, ControllerInfo
from flexlink_msgs_py.parameters.table import markdown
from flexlink_sim.model.params import robot_keys

__all__ = ["parameters_markdown"]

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

| name | meaning |
|---|---|
"""


def parameters_markdown() -> str:
    """The whole file: one section per node, in the suite's start order, then the robot."""
    rows = "".join(f"| `robot.{k}` | {v} |\n" for k, v in robot_keys().items())
    own = plugins.builtin()  # an installed plugin documents itself
    tables = (i.table for i in NODES.values() if not isinstance(i, ControllerInfo) or i.name in own)
    return _HEADER + markdown(tables) + _ROBOT + rows
