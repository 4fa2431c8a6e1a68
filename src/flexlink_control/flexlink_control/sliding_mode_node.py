"""Sliding-mode controller node (5.64–5.78), a managed node.

Needs the full state (normally ``state_estimate`` from the Kalman estimator, as in the
seed's §5.3.4.2; ``state_source: truth`` for the simulator's ground truth) and follows
``joint_reference`` (θ_d, θ̇_d, θ̈_d) or the ``setpoint`` parameter. Lifecycle, inputs,
saturation and the lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_msgs_py.ros_parameters import ParameterError, as_float, as_float_list, as_str, declare
from flexlink_msgs_py.runner import run_node
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.params import PresetError

from .controller_node import ControllerNode
from .sliding_mode import BOUNDARIES, SlidingModeController, SlidingModeGains

__all__ = ["SlidingModeNode", "main"]


class SlidingModeNode(ControllerNode):
    gain_parameters = ("lam", "eta", "delta_f", "boundary", "phi")

    def __init__(self, name: str = "sliding_mode_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        n = self.model.n_links
        declare(self, "lam", [2.0] * n, "Λ of the surfaces s = ė + Λ e (5.69)", units="1/s", read_only=False)
        declare(
            self, "eta", [1.0] * n, "η of the reaching condition (5.70)", units="rad/s^2", read_only=False
        )
        declare(self, "delta_f", [0.0] * n, "ΔF, bound on |f − f̂| (5.77)", units="rad/s^2", read_only=False)
        declare(self, "boundary", "sat", "switching function: " + " | ".join(BOUNDARIES), read_only=False)
        declare(self, "phi", 0.05, "boundary-layer width φ (sat, tanh)", units="rad/s", read_only=False)
        self.start()

    def make_gains(self, values: Mapping[str, Any]) -> SlidingModeGains:
        n = self.model.n_links
        return SlidingModeGains(
            np.array(as_float_list("lam", values["lam"], n, 1e-12)),
            np.array(as_float_list("eta", values["eta"], n, 1e-12)),
            np.array(as_float_list("delta_f", values["delta_f"], n, 0.0)),
            boundary=as_str("boundary", values["boundary"], BOUNDARIES),
            phi=as_float("phi", values["phi"], 1e-12),
        )

    def make_law(self, gains: SlidingModeGains) -> SlidingModeController:
        return SlidingModeController(self.model, gains)


def main(args: list[str] | None = None) -> int:
    return run_node(
        SlidingModeNode, "sliding_mode", (ParameterError, PresetError, ModeShapeError, ValueError), args=args
    )


if __name__ == "__main__":
    raise SystemExit(main())
