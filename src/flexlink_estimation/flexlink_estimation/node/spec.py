"""The estimator node's parameters and topology, as data (pure: no ROS import).

:data:`PARAMETERS` is the node's one parameter table (the noise bounds and defaults are
:class:`~flexlink_estimation.kalman.filter.FilterConfig`'s own); :func:`filter_config` turns its
validated values into the filter's configuration; :func:`topology` says what the node
subscribes and publishes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexlink_estimation.kalman.config import DISCRETISATIONS, MEASUREMENT_SETS, FilterConfig
from flexlink_msgs_py import topics
from flexlink_msgs_py.parameters.table import LOCKED, MODE, Bound, Param, ParamTable
from flexlink_msgs_py.runtime.sources import INPUT_SOURCES
from flexlink_msgs_py.runtime.stamps import MAX_STAMP_LEAD
from flexlink_msgs_py.topology import Topology
from flexlink_sim.node.spec import GAUGE_LINKS, GAUGE_POSITIONS, PRESET, RATE_HZ
from flexlink_sim.simulation.simulator import SimConfig

__all__ = ["MAX_BRIDGED_PERIODS", "PARAMETERS", "filter_config", "topology"]

#: a stamp gap up to this many periods is bridged by predictions; a longer one resets
MAX_BRIDGED_PERIODS = 100


def _noise(name: str, description: str, units: str = "") -> Param:
    return Param(name, "float", getattr(FilterConfig, name), description, units, FilterConfig.BOUNDS[name])


PARAMETERS = ParamTable(
    "estimator",
    (
        PRESET,
        MODE,
        RATE_HZ,
        Param(
            "measurements",
            "str",
            FilterConfig.measurements,
            "what the filter measures",
            choices=MEASUREMENT_SETS,
        ),
        GAUGE_LINKS,
        GAUGE_POSITIONS,
        Param(
            "discretisation",
            "str",
            FilterConfig.discretisation,
            "tustin (the seed's) or zoh",
            choices=DISCRETISATIONS,
        ),
        _noise("q_theta", "process noise density on joint accelerations"),
        _noise("q_v", "process noise density on modal accelerations"),
        _noise("r_position", "joint angle noise std", "rad"),
        _noise("r_velocity", "joint rate noise std", "rad/s"),
        _noise("r_strain", "strain noise std", "1/m"),
        _noise("r_strain_rate", "strain rate noise std", "1/(m s)"),
        Param(
            "disturbance_states",
            "bool",
            FilterConfig.disturbance_states,
            "estimate a random-walk joint torque disturbance",
        ),
        _noise("q_disturbance", "random-walk density of the disturbance", "(N m)^2/s"),
        _noise("p0_theta", "initial std of θ", "rad"),
        _noise("p0_v", "initial std of v", "m"),
        _noise("p0_rate", "initial std of the rates"),
        _noise("p0_disturbance", "initial std of d", "N m"),
        _noise("gate", "Mahalanobis gate on the NIS (0: off)"),
        MAX_STAMP_LEAD,
        INPUT_SOURCES,
        LOCKED,
        Param(
            "max_abs_joint_angle",
            "float",
            1e3,
            "a measured joint angle beyond this is refused (rejected_measurements), never used "
            "to restart the filter: not what the arm gives (159 turns); fixed at launch",
            "rad",
            Bound(1.0, 1e6),
        ),
        Param(
            "max_abs_joint_rate",
            "float",
            SimConfig.max_abs_rate,
            "a measured joint rate beyond this is refused (the simulator stops integrating "
            "beyond its own max_abs_rate, this default); a measured torque beyond the robot's "
            "actuator_limit is refused too; fixed at launch",
            "rad/s",
            Bound(1.0, 1e6),
        ),
        Param(
            "max_abs_coordinate",
            "float",
            SimConfig.max_abs_coordinate,
            "a measured strain beyond what the modal coordinates give at this amplitude (the "
            "simulator's divergence bound, this default; rates at max_abs_joint_rate), times 2, "
            "is refused; fixed at launch",
            bound=Bound(1e-6, 1e9),
        ),
        Param(
            "lockstep_output_subscribers",
            "int",
            1,
            "lockstep: matched subscribers state_estimate needs before the first estimate",
            bound=Bound(0, 100),
        ),
        Param(
            "lockstep_aux_subscribers",
            "int",
            0,
            "lockstep: matched subscribers vibration_modes and state_covariance need (a recorder)",
            bound=Bound(0, 100),
        ),
    ),
)


def filter_config(values: Mapping[str, Any]) -> FilterConfig:
    """The filter's configuration from the validated parameter values."""
    strain = values["measurements"] == "joints+strain"
    gauges = tuple(zip(values["gauge_links"], values["gauge_positions"], strict=True)) if strain else ()
    noise = {name: values[name] for name in FilterConfig.BOUNDS}
    return FilterConfig(
        dt=1.0 / values["rate_hz"],
        discretisation=values["discretisation"],
        measurements=values["measurements"],
        gauges=gauges,
        disturbance_states=values["disturbance_states"],
        **noise,
    )


def topology(values: Mapping[str, Any], sim_time: bool = False) -> Topology:
    """The estimator subscribes ``strain`` only when it measures strain."""
    strain = values.get("measurements", PARAMETERS["measurements"].default) == "joints+strain"
    return Topology(
        subscribes=(topics.JOINT_STATES, *((topics.STRAIN,) if strain else ())),
        publishes=(
            topics.STATE_ESTIMATE,
            topics.VIBRATION_MODES,
            topics.STATE_COVARIANCE,
            topics.DIAGNOSTICS,
        ),
        sim_time=sim_time,
    )
