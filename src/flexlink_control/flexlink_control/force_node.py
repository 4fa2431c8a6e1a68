"""Force controller node (5.47, 5.55–5.59), a managed node.

Presses the tip against the compliant surface with the normal force ``force_setpoint``
[N] (or the normal component of the latest ``force_reference``), after an approach in
free motion. The surface it believes in (``contact_point``, ``contact_normal``,
``contact_stiffness``) should be the simulator's (``scripts/launch.py`` passes the same
values to both). Needs the full state (``state_source``). Lifecycle, saturation and the
lockstep protocol: :mod:`flexlink_control.controller_node`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from flexlink_msgs_py import convert, qos, topics
from flexlink_msgs_py.ros_parameters import ParameterError, as_float, as_float_list, as_int, declare
from flexlink_msgs_py.runner import run_node
from flexlink_sim.contact import ContactSurface
from flexlink_sim.modes import ModeShapeError
from flexlink_sim.params import PresetError

from .controller_node import ControllerNode
from .force import ForceController, ForceGains

__all__ = ["ForceNode", "main"]


class ForceNode(ControllerNode):
    gain_parameters = ("k1", "k2", "ik_gain", "ik_iterations", "approach_speed", "contact_tolerance")

    def __init__(self, name: str = "force_controller", **kwargs: Any):
        super().__init__(name, **kwargs)
        n = self.model.n_links
        declare(
            self,
            "k1",
            [2.0, 0.5][:n] + [1.0] * max(0, n - 2),
            "K_1 of (5.57)",
            units="N m/rad",
            read_only=False,
        )
        declare(
            self,
            "k2",
            [0.5, 0.05][:n] + [0.1] * max(0, n - 2),
            "K_2 of (5.57), as −K_2 θ̇",
            units="N m s/rad",
            read_only=False,
        )
        declare(
            self, "ik_gain", 200.0, "K_P of the inverse kinematics (5.58)", units="1/(m^2 s)", read_only=False
        )
        declare(
            self,
            "ik_iterations",
            1,
            "inverse-kinematics iterations per sample",
            int_range=(1, 1000),
            read_only=False,
        )
        declare(
            self, "approach_speed", 0.05, "speed of the approach to the surface", units="m/s", read_only=False
        )
        declare(
            self, "contact_tolerance", 1e-3, "distance that counts as contact", units="m", read_only=False
        )
        self.force_setpoint = as_float(
            "force_setpoint",
            declare(self, "force_setpoint", 0.5, "desired normal force F_d", units="N", read_only=False),
            0.0,
        )
        self.surface = ContactSurface(
            np.array(
                as_float_list(
                    "contact_point",
                    declare(self, "contact_point", [0.6, 0.0], "a point p_e of the surface", units="m"),
                    2,
                )
            ),
            np.array(
                as_float_list(
                    "contact_normal", declare(self, "contact_normal", [1.0, 0.0], "inward normal η"), 2
                )
            ),
            as_float(
                "contact_stiffness",
                declare(self, "contact_stiffness", 1000.0, "surface stiffness K_e", units="N/m"),
                1e-12,
            ),
        )
        target = declare(
            self,
            "contact_target",
            [],
            "contact point on the surface; [] = the point nearest the tip at activation",
            units="m",
        )
        self.target = None if target in ([], ()) else np.array(as_float_list("contact_target", target, 2))
        self.dt = 1.0 / as_float(
            "rate_hz", declare(self, "rate_hz", 1000.0, "sampling rate T_s⁻¹ of (5.58)", units="Hz"), 1.0, 1e5
        )
        self.start()

    def make_gains(self, values: Mapping[str, Any]) -> ForceGains:
        n = self.model.n_links
        return ForceGains(
            np.array(as_float_list("k1", values["k1"], n, 1e-12)),
            np.array(as_float_list("k2", values["k2"], n, 1e-12)),
            ik_gain=as_float("ik_gain", values["ik_gain"], 1e-12),
            ik_iterations=as_int("ik_iterations", values["ik_iterations"], 1, 1000),
            approach_speed=as_float("approach_speed", values["approach_speed"], 1e-12),
            contact_tolerance=as_float("contact_tolerance", values["contact_tolerance"], 0.0),
        )

    def make_law(self, gains: ForceGains) -> ForceController:
        return ForceController(self.model, self.surface, gains, self.dt, self.force_setpoint, self.target)

    def configure_extra(self) -> None:
        self._entities.append(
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
            self.counters["rejected_references"] += 1
            self.publish_diagnostics(convert.WARN, f"rejected force_reference: {exc}")
            return
        self._set_force(force)

    def _set_force(self, force: float) -> None:
        self.force_setpoint = force
        if isinstance(self.law, ForceController):
            self.law.set_force(force)

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        force = None
        for p in params:
            if p.name == "force_setpoint":
                try:
                    force = as_float("force_setpoint", p.value, 0.0)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        result = super().on_set_parameters(params)
        if result.successful and force is not None:
            self._set_force(force)
        return result


def main(args: list[str] | None = None) -> int:
    return run_node(ForceNode, "force", (ParameterError, PresetError, ModeShapeError, ValueError), args=args)


if __name__ == "__main__":
    raise SystemExit(main())
