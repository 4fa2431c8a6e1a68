"""The node that hosts any controller plugin (:mod:`flexlink_control.plugins`).

    .venv/bin/controller --ros-args -p controller:=my_pd -p preset:=deluca ...
    ros2 run flexlink_control controller --ros-args -p controller:=my_pd ...

The ``controller`` parameter names the plugin; the node then declares the common
controller rows and the plugin's own (``--help --ros-args -p controller:=NAME`` lists
them; ``--help`` alone the common ones), builds the law on configure from the plugin's
gains and runs it with the same lifecycle, hand-over, lockstep protocol, saturation,
diagnostics and fault handling as the built-in controllers
(:mod:`flexlink_control.controller_node`). ``launch.py`` starts it for any plugin that
does not bring a node class of its own.
"""

from __future__ import annotations

import sys
from typing import Any

from flexlink_msgs_py.param_table import ParamTable
from flexlink_msgs_py.runner import run_node

from . import plugins
from .controller_node import ControllerNode
from .controller_spec import COMMON, table

__all__ = ["PluginControllerNode", "main"]


class PluginControllerNode(ControllerNode):
    def __init__(self, name: str = "controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        self.start()


def help_table(args: list[str]) -> ParamTable:
    """The table ``--help`` prints: the named plugin's (``-p controller:=NAME`` given after
    ``--ros-args``), else the rows every controller has."""
    named = [a.split(":=", 1)[1] for a in args if a.startswith("controller:=")]
    if named and named[-1] in plugins.plugins():
        return table(named[-1])
    return COMMON


def main(args: list[str] | None = None) -> int:
    argv = sys.argv[1:] if args is None else args
    return run_node(PluginControllerNode, "controller", args=args, table=help_table(argv))


if __name__ == "__main__":
    raise SystemExit(main())
