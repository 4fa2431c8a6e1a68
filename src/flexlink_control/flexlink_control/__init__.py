"""flexlink_control: control laws for flexible-link arms (pure) and their nodes."""

from .energy import EnergyController, EnergyGains
from .inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from .sliding_mode import SlidingModeGains, SlidingModeOutput, sliding_mode_torque

__all__ = [
    "EnergyController",
    "EnergyGains",
    "InverseDynamicsGains",
    "SlidingModeGains",
    "SlidingModeOutput",
    "inverse_dynamics_torque",
    "sliding_mode_torque",
]
