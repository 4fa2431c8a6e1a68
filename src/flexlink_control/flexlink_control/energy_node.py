"""Energy-based controller node (5.23), a managed node that needs no model of the arm's
dynamics and no estimator.

Subscribes ``joint_states`` (θ, θ̇ as measured) and ``strain`` (one gauge per link,
``strain_gauges``; the seed uses each link's base), joined by stamp, and drives the
joints to the ``setpoint`` (or ``joint_reference``'s θ_d). The strain integral is reset on
every activation. Gains ``kp``, ``kd``, ``ki``: :data:`flexlink_control.controller_spec.GAINS`.
Lifecycle, saturation and the lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from typing import Any

from flexlink_msgs_py.runner import run_node

from .controller_node import ControllerNode
from .controller_spec import table
from .energy import EnergyController, EnergyGains

__all__ = ["EnergyNode", "main"]


class EnergyNode(ControllerNode):
    controller = "energy"

    def __init__(self, name: str = "energy_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        self.start()

    def strain_gauges(self) -> list[str]:
        return list(self.params["strain_gauges"])

    def make_law(self, gains: EnergyGains) -> EnergyController:
        return EnergyController(gains)


def main(args: list[str] | None = None) -> int:
    return run_node(EnergyNode, "energy", args=args, table=table("energy"))


if __name__ == "__main__":
    raise SystemExit(main())
