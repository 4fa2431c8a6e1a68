"""flexlink_control: control laws for flexible-link arms and what runs them.

:mod:`.laws` (pure: the law protocol, the plugin API, the laws), :mod:`.reference`
(trajectories, shapers), :mod:`.node` (the controller node that hosts any law),
:mod:`.suite` (experiments, launch, registry), :mod:`.studies` (dispatch, sweeps, Monte
Carlo, the report) and :mod:`.cli` (the command lines).
"""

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
