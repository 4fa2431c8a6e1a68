"""Force controller node (5.47, 5.55–5.59), a managed node.

Presses the tip against the compliant surface with the normal force ``force_setpoint``
[N] (or the normal component of the latest ``force_reference``), after an approach in
free motion. The surface it believes in (``contact_point``, ``contact_normal``,
``contact_stiffness``) should be the simulator's (``scripts/launch.py`` passes the same
values to both). Needs the full state (``state_source``). Parameters:
:data:`flexlink_control.controller_spec.GAINS`. Lifecycle, saturation and the lockstep
protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped

from flexlink_msgs_py import convert, qos, topics
from flexlink_msgs_py.param_table import ParameterError
from flexlink_msgs_py.runner import run_node
from flexlink_sim.contact import ContactSurface

from .controller_node import ControllerNode
from .controller_spec import table
from .force import ForceController, ForceGains

__all__ = ["ForceNode", "main"]


class ForceNode(ControllerNode):
    controller = "force"

    def __init__(self, name: str = "force_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        p = self.params
        self.surface = ContactSurface(
            np.array(p["contact_point"]), np.array(p["contact_normal"]), p["contact_stiffness"]
        )
        target = p["contact_target"]
        if len(target) not in (0, 2):
            raise ParameterError(f"parameter 'contact_target' must be [] or 2 numbers, got {target!r}")
        self.target = np.array(target) if target else None
        self.force_setpoint: float = p["force_setpoint"]
        self.start()

    def make_law(self, gains: ForceGains) -> ForceController:
        dt = 1.0 / self.params["rate_hz"]
        return ForceController(self.model, self.surface, gains, dt, self.force_setpoint, self.target)

    def configure_extra(self) -> None:
        self.io.add(
            self.create_subscription(
                WrenchStamped, topics.FORCE_REFERENCE, self.on_force_reference, qos.COMMAND_QOS
            )
        )

    def on_force_reference(self, msg: WrenchStamped) -> None:
        try:
            force = float(self.surface.unit_normal @ convert.read_force_reference(msg))
            if force < 0.0:
                raise convert.ConversionError(f"the surface cannot pull: normal force {force:g} N < 0")
        except convert.ConversionError as exc:
            self.reject("rejected_references", f"rejected force_reference: {exc}")
            return
        self._set_force(force)

    def _set_force(self, force: float) -> None:
        self.force_setpoint = force
        if isinstance(self.law, ForceController):
            self.law.set_force(force)

    def on_parameters(self, changes: dict[str, Any]) -> None:
        super().on_parameters(changes)
        if "force_setpoint" in changes:
            self._set_force(changes["force_setpoint"])


def main(args: list[str] | None = None) -> int:
    return run_node(ForceNode, "force", args=args, table=table("force"))


if __name__ == "__main__":
    raise SystemExit(main())
