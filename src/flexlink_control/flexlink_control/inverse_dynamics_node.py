"""Inverse-dynamics controller node (5.9–5.10), a managed node in front of the simulator
or a real arm.

Subscribes the full state (``state_source: estimate`` → ``state_estimate``, ``truth`` →
``sim/true_state``) and ``joint_reference`` (overrides the ``setpoint`` parameter);
publishes ``effort_controller/commands`` while active. Gains ``kp``, ``kd``:
:data:`flexlink_control.controller_spec.GAINS`. Lifecycle, inputs, saturation and the
lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from typing import Any

from flexlink_msgs_py.runner import run_node

from .controller_node import ControllerNode
from .controller_spec import table
from .inverse_dynamics import InverseDynamicsController, InverseDynamicsGains

__all__ = ["InverseDynamicsNode", "main"]


class InverseDynamicsNode(ControllerNode):
    controller = "inverse_dynamics"

    def __init__(self, name: str = "inverse_dynamics_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        self.start()

    def make_law(self, gains: InverseDynamicsGains) -> InverseDynamicsController:
        return InverseDynamicsController(self.model, gains)


def main(args: list[str] | None = None) -> int:
    return run_node(InverseDynamicsNode, "inverse_dynamics", args=args, table=table("inverse_dynamics"))


if __name__ == "__main__":
    raise SystemExit(main())
