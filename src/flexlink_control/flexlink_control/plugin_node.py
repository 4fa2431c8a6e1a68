"""The node that hosts any controller plugin (:mod:`flexlink_control.plugins`).

    .venv/bin/controller --ros-args -p controller:=my_pd -p preset:=deluca ...
    ros2 run flexlink_control controller --ros-args -p controller:=my_pd ...

The ``controller`` parameter names the plugin; the node then declares the common
controller rows and the plugin's own (``--help`` before ``--ros-args`` lists the common
ones), builds the law on configure from the plugin's gains and runs it with the same
lifecycle, hand-over, lockstep protocol, saturation, diagnostics and fault handling as
the built-in controllers (:mod:`flexlink_control.controller_node`). ``launch.py`` starts
it for any plugin that does not bring a node class of its own.
"""

from __future__ import annotations

from typing import Any

from flexlink_msgs_py.runner import run_node

from .controller_node import ControllerNode
from .controller_spec import COMMON

__all__ = ["PluginControllerNode", "main"]


class PluginControllerNode(ControllerNode):
    def __init__(self, name: str = "controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        self.start()


def main(args: list[str] | None = None) -> int:
    return run_node(PluginControllerNode, "controller", args=args, table=COMMON)


if __name__ == "__main__":
    raise SystemExit(main())
