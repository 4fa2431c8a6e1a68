"""flexlink_control: control laws for flexible-link arms (pure) and their nodes."""

from .inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque

__all__ = ["InverseDynamicsGains", "inverse_dynamics_torque"]
