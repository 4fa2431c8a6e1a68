"""Sliding-mode controller node (5.64–5.78), a managed node, usually on Kalman estimates.

Subscribes the full state (``state_source``) and ``joint_reference``; publishes
``effort_controller/commands`` while active. Gains ``lam``, ``eta``, ``delta_f``,
``boundary``, ``phi``: :data:`flexlink_control.controller_spec.GAINS`. Lifecycle,
inputs, saturation and the lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from typing import Any

from flexlink_msgs_py.runner import run_node

from .controller_node import ControllerNode
from .controller_spec import table
from .sliding_mode import SlidingModeController, SlidingModeGains

__all__ = ["SlidingModeNode", "main"]


class SlidingModeNode(ControllerNode):
    controller = "sliding_mode"

    def __init__(self, name: str = "sliding_mode_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        self.start()

    def make_law(self, gains: SlidingModeGains) -> SlidingModeController:
        return SlidingModeController(self.model, gains)


def main(args: list[str] | None = None) -> int:
    return run_node(SlidingModeNode, "sliding_mode", args=args, table=table("sliding_mode"))


if __name__ == "__main__":
    raise SystemExit(main())
