"""flexlink_control: control laws for flexible-link arms (pure) and their nodes."""

from .energy import EnergyController, EnergyGains
from .force import ForceController, ForceGains
from .interface import Controller, ControlOutput, Reference, Sample
from .inverse_dynamics import InverseDynamicsController, InverseDynamicsGains, inverse_dynamics_torque
from .sliding_mode import SlidingModeController, SlidingModeGains, SlidingModeOutput, sliding_mode_torque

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
