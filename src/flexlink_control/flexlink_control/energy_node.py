"""Energy-based controller node (5.23), a managed node that needs no model of the arm's
dynamics and no estimator.

Subscribes ``joint_states`` (θ, θ̇ as measured) and ``strain`` (one gauge per link,
``strain_gauges``; the seed uses each link's base), joined by stamp, and drives the
joints to the ``setpoint`` (or ``joint_reference``'s θ_d). The strain integral is reset on
every activation. Lifecycle, saturation and the lockstep protocol:
:mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlink_msgs_py import names
from flexlink_msgs_py.ros_parameters import ParameterError, as_float_list, declare
from flexlink_msgs_py.runner import run_node
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.params import PresetError

from .controller_node import ControllerNode
from .energy import EnergyController, EnergyGains

__all__ = ["EnergyNode", "main"]


class EnergyNode(ControllerNode):
    gain_parameters = ("kp", "kd", "ki")

    def __init__(self, name: str = "energy_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        n = self.model.n_links
        extra = [1.0] * max(0, n - 2)
        declare(self, "kp", [1.9, 5.6][:n] + extra, "K_p of (5.23)", units="N m/rad", read_only=False)
        declare(self, "kd", [7.2, 23.3][:n] + extra, "K_d of (5.23)", units="N m s/rad", read_only=False)
        declare(
            self,
            "ki",
            [0.1, 0.1][:n] + [0.1] * max(0, n - 2),
            "K_i of (5.23)",
            units="N m^3 s",
            read_only=False,
        )
        gauges = declare(
            self,
            "strain_gauges",
            names.gauge_names(range(n)),
            "strain gauge used for each joint (names on the strain topic)",
        )
        if (
            not isinstance(gauges, list | tuple)
            or len(gauges) != n
            or not all(isinstance(g, str) and g for g in gauges)
        ):
            raise ParameterError(f"parameter 'strain_gauges' must be {n} gauge names, got {gauges!r}")
        self._gauges = list(gauges)
        self.start()

    def strain_gauges(self) -> list[str]:
        return self._gauges

    def make_gains(self, values: Mapping[str, Any]) -> EnergyGains:
        n = self.model.n_links
        return EnergyGains(*(np.array(as_float_list(k, values[k], n, 1e-12)) for k in ("kp", "kd", "ki")))

    def make_law(self, gains: EnergyGains) -> EnergyController:
        return EnergyController(gains)


def main(args: list[str] | None = None) -> int:
    return run_node(
        EnergyNode, "energy", (ParameterError, PresetError, ModeShapeError, ValueError), args=args
    )


if __name__ == "__main__":
    raise SystemExit(main())
