"""flexlink_sim: the robot model of flexible-link arms and the simulator.

:mod:`.model` (pure numpy/scipy) and :mod:`.compiled` (its numba kernels) are the one
model of the project; :mod:`.simulation` steps it; :mod:`.node` is the simulator node.
"""

from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import (
    ArmModel,
    AssumedModesModel,
    ConstantInertiaModel,
    StateIndex,
    build_model,
    dynamics,
)
from flexlink_sim.model.integrators import integrate_rk4, rk4_step
from flexlink_sim.model.kinematics import Kinematics
from flexlink_sim.model.modes import ModeShapeError, ModeShapes, clamped_mass_modes
from flexlink_sim.model.params import PRESETS, LinkParams, PresetError, RobotParams, load_preset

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
