"""The identification study's glue: the gauges a bag's experiment names, the strain
left out on request, a bag of another arm refused; the fitted robot file loads back as
the fitted arm (no ROS: measurements built here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexlink_control.studies.identify import IdentifyRun, fitted_robot_text, recording_of
from flexlink_msgs_py.bag.measurements import Measurements
from flexlink_sim.model.params import load_preset, preset_path
from flexlink_sim.simulation.identification import Estimate, Identification, IdentificationError, with_free
from flexlink_sim.simulation.identification import FreeParameter as Free


def measurements(n: int = 2, gauges: int = 2, experiment: dict | None = None) -> Measurements:
    K = 50
    t = np.arange(K) * 1e-3
    z = np.zeros((K, n))
    return Measurements(
        path=Path("bag"),
        experiment=experiment or {},
        t=t,
        joint_names=tuple(f"joint{i + 1}" for i in range(n)),
        position=z,
        velocity=z,
        effort=z,
        gauge_names=tuple(f"link{i + 1}_gauge1" for i in range(gauges)),
        strain=np.zeros((K, gauges)),
        time_base="sim",
    )


def test_the_gauges_are_the_experiments_else_each_links_base():
    deluca = load_preset("deluca")
    rec = recording_of(measurements(experiment={"simulator": {"gauge_positions": [0.1, 0.2]}}), deluca)
    assert rec.gauges == ((0, 0.1), (1, 0.2))
    assert recording_of(measurements(), deluca).gauges == ((0, 0.0), (1, 0.0))
    assert recording_of(measurements(), deluca, strain=False).strain is None


def test_a_bag_that_does_not_fit_the_arm_is_refused():
    deluca = load_preset("deluca")
    with pytest.raises(IdentificationError, match="1 gauges in the bag"):
        recording_of(measurements(gauges=1), deluca)
    with pytest.raises(IdentificationError, match="1 joints in the bag, 2 in deluca"):
        recording_of(measurements(n=1, gauges=1), deluca, gauges=[(0, 0.0)])


def test_the_fitted_robot_file_is_the_fitted_arm(tmp_path):
    start = load_preset("deluca")
    free = [Free.parse("link_flexural_rigidity", start), Free.parse("hub_inertia[0]", start)]
    fitted = with_free(start, free, [1.1, 0.9])
    estimates = tuple(
        Estimate(f.name, f.units, f.start(start), f.start(fitted), (0.001,) * len(f.start(start)), s, 0.001)
        for f, s in zip(free, [1.1, 0.9], strict=True)
    )
    z = np.zeros(2)
    result = Identification(
        fitted, estimates, np.eye(2), z, z, (), z, z, z, z, z, z, 1.0, 1, 1, 1, 0.0, "converged"
    )
    run = IdentifyRun(tmp_path / "bag", str(preset_path("deluca")), start, result, ())
    path = tmp_path / "fitted.yaml"
    path.write_text(fitted_robot_text(run))
    back = load_preset(path)
    assert back.name == "deluca_fitted"
    assert [link.flexural_rigidity for link in back.links] == pytest.approx([1.1, 1.1], rel=1e-12)
    assert back.hub_inertia == pytest.approx((0.09, 0.1), rel=1e-12)
    assert back.payload_mass == start.payload_mass
    assert "#   hub_inertia[0] = 0.09 ± 0.001 kg m^2" in path.read_text()
