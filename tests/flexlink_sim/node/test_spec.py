"""The simulator's table builds the core's configuration, and the batched divergence
check is the simulator's own."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.params import load_preset
from flexlink_sim.node import spec
from flexlink_sim.node.robot_parameters import FIRST
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator, diverged

MODEL = build_model(load_preset("deluca"))
TABLE = spec.PARAMETERS.without(*FIRST)


def test_the_defaults_give_the_cores_defaults():
    config = spec.sim_config(TABLE.validate({}, spec.sizes(MODEL)), MODEL)
    n, N = MODEL.n_links, MODEL.n_coordinates
    want = SimConfig(
        dt=1e-3,
        x0=np.zeros(2 * N),
        max_effort=np.full(n, 100.0),
        gauges=((0, 0.0), (1, 0.0)),
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise.none(n, 2),
    )
    for field in ("dt", "substeps", "gauges", "contact", "max_abs_coordinate", "max_abs_rate", "seed"):
        assert getattr(config, field) == getattr(want, field), field
    np.testing.assert_array_equal(config.x0, want.x0)
    np.testing.assert_array_equal(config.max_effort, want.max_effort)


def test_values_land_where_the_core_expects_them():
    values = TABLE.validate(
        {
            "rate_hz": 500,
            "initial_positions": [0.1, 0.2],
            "initial_modes": [1e-3, 0.0, 0.0, 2e-3],
            "initial_velocities": [0.3, 0.4],
            "contact_enabled": True,
            "contact_point": [0.8, 0.0],
            "gauge_links": [1],
            "gauge_positions": [0.25],
            "noise_strain_std": [0.5],
            "noise_strain_rate_std": [0.0],
        },
        spec.sizes(MODEL),
    )
    config = spec.sim_config(values, MODEL)
    assert config.dt == 2e-3
    np.testing.assert_array_equal(config.x0, [0.1, 0.2, 1e-3, 0.0, 0.0, 2e-3, 0.3, 0.4, 0, 0, 0, 0])
    assert config.gauges == ((1, 0.25),)
    assert config.contact is not None
    assert config.contact.stiffness == 1000.0
    Simulator(MODEL, config)  # the core takes it


def test_a_gauge_count_mismatch_names_the_parameter():
    with pytest.raises(ParameterError, match="'noise_strain_std' must have 1 entries"):
        TABLE.validate({"gauge_links": [0], "gauge_positions": [0.0]}, spec.sizes(MODEL))


def test_start_requirements_take_only_published_topics():
    assert spec.start_requirements(["", "joint_states=2", "/clock=3"]) == {"joint_states": 2, "/clock": 3}
    for bad in ("state_estimate=1", "joint_states", "joint_states=two"):
        with pytest.raises(ParameterError, match="start_subscribers"):
            spec.start_requirements([bad])


@pytest.mark.parametrize(
    ("index", "value", "gone"),
    [(None, 0.0, False), (2, 1e3 + 1, True), (2, 999.0, False), (9, 1e4 + 1, True), (0, np.nan, True)],
)
def test_the_batched_divergence_check_is_the_simulators(index, value, gone):
    config = spec.sim_config(TABLE.validate({}, spec.sizes(MODEL)), MODEL)
    x = np.zeros(2 * MODEL.n_coordinates)
    if index is not None:
        x[index] = value
    sim = Simulator(MODEL, config)
    assert (sim._divergence(x) is not None) == gone
    batch = np.stack([np.zeros_like(x), x], axis=1)
    assert list(diverged(batch, MODEL.index, config.max_abs_coordinate, config.max_abs_rate)) == [False, gone]
