"""flexlink_sim: the robot model of flexible-link arms (pure numpy/scipy) and the simulator.

The model never imports rclpy; the node adapters live in ``*_node.py`` modules.
"""

from .contact import ContactSurface
from .integrators import integrate_rk4, rk4_step
from .kinematics import Kinematics
from .model import (
    ArmModel,
    AssumedModesModel,
    ConstantInertiaModel,
    StateIndex,
    build_model,
    dynamics,
)
from .modes import ModeShapeError, ModeShapes, clamped_mass_modes
from .params import PRESETS, LinkParams, PresetError, RobotParams, load_preset

__all__ = [
    "PRESETS",
    "ArmModel",
    "AssumedModesModel",
    "ConstantInertiaModel",
    "ContactSurface",
    "Kinematics",
    "LinkParams",
    "ModeShapeError",
    "ModeShapes",
    "PresetError",
    "RobotParams",
    "StateIndex",
    "build_model",
    "clamped_mass_modes",
    "dynamics",
    "integrate_rk4",
    "load_preset",
    "rk4_step",
]
