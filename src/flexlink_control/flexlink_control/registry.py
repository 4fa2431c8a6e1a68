"""The controllers a suite can load: name → node module, class, node name and inputs.

Plain data (no ROS import), shared by ``scripts/launch.py`` and
``scripts/switch_controller.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CONTROLLERS", "ControllerInfo"]


@dataclass(frozen=True)
class ControllerInfo:
    """module/cls: the node; node: its default node name; inputs: as the law's
    :attr:`~flexlink_control.interface.Controller.inputs`."""

    module: str
    cls: str
    node: str
    inputs: frozenset[str]


CONTROLLERS: dict[str, ControllerInfo] = {
    "inverse_dynamics": ControllerInfo(
        "flexlink_control.inverse_dynamics_node",
        "InverseDynamicsNode",
        "inverse_dynamics_controller",
        frozenset({"state"}),
    ),
    "energy": ControllerInfo(
        "flexlink_control.energy_node", "EnergyNode", "energy_controller", frozenset({"joints", "strain"})
    ),
    "sliding_mode": ControllerInfo(
        "flexlink_control.sliding_mode_node",
        "SlidingModeNode",
        "sliding_mode_controller",
        frozenset({"state"}),
    ),
    "force": ControllerInfo(
        "flexlink_control.force_node", "ForceNode", "force_controller", frozenset({"state"})
    ),
}
