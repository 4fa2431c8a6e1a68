"""flexlink_control: control laws for flexible-link arms (pure) and their nodes."""

from flexlink_control.laws.energy import EnergyController, EnergyGains
from flexlink_control.laws.force import ForceController, ForceGains
from flexlink_control.laws.inverse_dynamics import (
    InverseDynamicsController,
    InverseDynamicsGains,
    inverse_dynamics_torque,
)
from flexlink_control.laws.protocol import Controller, ControlOutput, Reference, Sample
from flexlink_control.laws.sliding_mode import (
    SlidingModeController,
    SlidingModeGains,
    SlidingModeOutput,
    sliding_mode_torque,
)

__all__ = [
    "ControlOutput",
    "Controller",
    "EnergyController",
    "EnergyGains",
    "ForceController",
    "ForceGains",
    "InverseDynamicsController",
    "InverseDynamicsGains",
    "Reference",
    "Sample",
    "SlidingModeController",
    "SlidingModeGains",
    "SlidingModeOutput",
    "inverse_dynamics_torque",
    "sliding_mode_torque",
]
