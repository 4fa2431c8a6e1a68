"""Inverse-dynamics controller node (5.9–5.10), a managed node in front of the simulator
or a real arm.

Subscribes the full state (``state_source: estimate`` → ``state_estimate``, ``truth`` →
``sim/true_state``) and ``joint_reference`` (overrides the ``setpoint`` parameter);
publishes ``effort_controller/commands`` while active. Lifecycle, inputs, saturation and
the lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_msgs_py.ros_parameters import ParameterError, as_float_list, declare
from flexlink_msgs_py.runner import run_node
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.params import PresetError

from .controller_node import ControllerNode
from .inverse_dynamics import InverseDynamicsController, InverseDynamicsGains

__all__ = ["InverseDynamicsNode", "main"]


class InverseDynamicsNode(ControllerNode):
    gain_parameters = ("kp", "kd")

    def __init__(self, name: str = "inverse_dynamics_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        n = self.model.n_links
        declare(
            self,
            "kp",
            [10.5, 15.5][:n] + [10.0] * max(0, n - 2),
            "K_p of (5.10)",
            units="1/s^2",
            read_only=False,
        )
        declare(
            self,
            "kd",
            [10.9, 15.0][:n] + [10.0] * max(0, n - 2),
            "K_d of (5.10)",
            units="1/s",
            read_only=False,
        )
        self.start()

    def make_gains(self, values: Mapping[str, Any]) -> InverseDynamicsGains:
        n = self.model.n_links
        return InverseDynamicsGains(
            np.array(as_float_list("kp", values["kp"], n, 1e-12)),
            np.array(as_float_list("kd", values["kd"], n, 1e-12)),
        )

    def make_law(self, gains: InverseDynamicsGains) -> InverseDynamicsController:
        return InverseDynamicsController(self.model, gains)


def main(args: list[str] | None = None) -> int:
    return run_node(
        InverseDynamicsNode,
        "inverse_dynamics",
        (ParameterError, PresetError, ModeShapeError, ValueError),
        args=args,
    )


if __name__ == "__main__":
    raise SystemExit(main())
