"""The simulator's saturation: what max_effort clips is applied clipped, counted and kept."""

from __future__ import annotations

import numpy as np

from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

from ...conftest import model_of


def test_a_clipped_command_is_counted_with_its_largest_cut():
    model = model_of("deluca")
    n, N = model.n_links, model.n_coordinates
    config = SimConfig(
        dt=1e-3,
        x0=np.zeros(2 * N),
        max_effort=np.array([2.0, 1.0]),
        gauges=(),
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise.none(n, 0),
        validity=None,
    )
    sim = Simulator(model, config)
    sim.step(np.array([1.5, -0.5]))  # within the limits
    assert sim.saturated_steps == 0
    assert sim.last_saturation is None
    sim.step(np.array([1e308, -1.5]))
    np.testing.assert_array_equal(sim.applied_effort, [2.0, -1.0])
    assert sim.saturated_steps == 1
    assert sim.last_saturation == (0, 1e308, 2.0)
    sim.step(np.array([0.0, -1.5]))
    assert sim.saturated_steps == 2
    assert sim.last_saturation == (1, -1.5, -1.0)
