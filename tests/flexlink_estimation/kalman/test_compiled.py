"""The compiled filter against filterpy (the reference): predict, update and the
re-linearisation, on every preset, both discretisations, both measurement sets, with and
without disturbance states, each step from the same state: ≤ 1e-12 relative on the
estimate and the covariance. A re-linearised prediction solves with M(q); there the bound
is the reference's own rounding floor when it is larger, 4 ε cond(M): deluca's M has
cond ≈ 8e3, and the reference itself, fed M from the point sums instead of the expansion
(equal to 2e-16), moves its B_d by 2e-13 and its prediction by ~1e-12. Likewise an
update solves with the innovation covariance S: 4 ε cond(S) when larger."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig, FilterError
from flexlink_sim.model.dynamics import NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PRESETS, load_preset
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

RTOL = 1e-12


def model_of(preset: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        return build_model(load_preset(preset))


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


CASES = [
    (preset, discretisation, measurements, dist)
    for preset in PRESETS
    for discretisation in ("tustin", "zoh")
    for measurements in ("joints", "joints+strain")
    for dist in (False, True)
]


@pytest.mark.parametrize(("preset", "discretisation", "measurements", "dist"), CASES)
def test_compiled_steps_equal_filterpy(
    preset: str, discretisation: str, measurements: str, dist: bool
) -> None:
    model = model_of(preset)
    n = model.n_links
    gauges = tuple((i, 0.1) for i in range(n)) if measurements == "joints+strain" else ()
    config = FilterConfig(
        dt=1e-3,
        discretisation=discretisation,
        measurements=measurements,
        gauges=gauges,
        disturbance_states=dist,
        gate=1e8,
    )
    fast, slow = ArmKalmanFilter(model, config), ArmKalmanFilter(model, config, compiled=False)
    synced = ArmKalmanFilter(model, config)
    assert fast.compiled
    assert not slow.compiled
    rng = np.random.default_rng(2)
    N = model.n_coordinates
    x0 = np.zeros(2 * N)
    x0[:n] = 0.3
    noise = MeasurementNoise(
        np.full(n, 1e-3), np.full(n, 1e-3), np.full(len(gauges), 1e-4), np.full(len(gauges), 1e-3)
    )
    arm = Simulator(model, SimConfig(1e-3, x0, np.full(n, 5.0), gauges, Disturbance.none(n), noise, seed=4))
    for k in range(60):
        tau = rng.normal(size=n) * 0.5
        arm.step(tau)
        m = arm.measure()
        z = fast.measurement(m.position, m.velocity, m.strain, m.strain_rate)
        if k == 30:
            z[0] += 1e3  # an outlier: both gate it
        synced.kf.x, synced.kf.P = slow.kf.x.copy(), slow.kf.P.copy()  # each step from the same state
        tol = RTOL
        if model.params.physical:
            tol = max(RTOL, 4 * np.finfo(float).eps * np.linalg.cond(model.mass_matrix(slow.kf.x[:N])))
        for kf in (fast, slow, synced):
            kf.predict(tau)
        assert relative(synced.kf.x, slow.kf.x) <= tol
        assert relative(synced.P, slow.P) <= tol
        prior_x, prior_P = slow.kf.x.copy(), slow.P.copy()
        accepted = slow.update(z)
        synced.kf.x, synced.kf.P = prior_x, prior_P
        assert synced.update(z) == accepted
        assert fast.update(z) == accepted
        tol = max(RTOL, 4 * np.finfo(float).eps * np.linalg.cond(slow.kf.S))  # the update solves with S
        assert relative(synced.kf.x, slow.kf.x) <= tol
        assert relative(synced.P, slow.P) <= tol
        assert synced.nis == pytest.approx(slow.nis, rel=1e-10)
    # run on its own for 60 steps, the compiled filter has drifted by rounding only
    assert relative(fast.kf.x, slow.kf.x) <= 1e-9
    assert relative(fast.P, slow.P) <= 1e-9
    assert fast.rejected == slow.rejected == 1
    np.testing.assert_allclose(fast.kf.x_post, fast.kf.x)


def test_a_compiled_filter_fails_as_the_reference_does() -> None:
    model = model_of("deluca")
    for compiled in (True, False):
        kf = ArmKalmanFilter(model, FilterConfig(dt=1e-3), compiled=compiled)
        kf.kf.P = kf.kf.P * np.nan
        with pytest.raises(FilterError, match="not finite"):
            kf.predict(np.zeros(2))


def test_the_estimator_node_starts_without_filterpy_or_scipy_signal() -> None:
    """The compiled filter keeps its arrays itself: filterpy (and scipy.stats, 0.6 s of
    start-up) is imported only for the reference filter; the zoh discretisation is one
    ``expm``, not ``scipy.signal`` (0.9 s of start-up)."""
    code = (
        "import sys, flexlink_estimation.node.estimator_node\n"
        "slow = ('filterpy', 'scipy.signal', 'scipy.stats')\n"
        "assert not [m for m in slow if m in sys.modules], [m for m in slow if m in sys.modules]\n"
        "from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig\n"
        "from flexlink_sim.model.dynamics import build_model\n"
        "from flexlink_sim.model.params import load_preset\n"
        "model = build_model(load_preset('deluca'))\n"
        "for d in ('zoh', 'tustin'):\n"
        "    kf = ArmKalmanFilter(model, FilterConfig(dt=1e-3, discretisation=d))\n"
        "    kf.predict([0.0, 0.0])\n"
        "assert not [m for m in slow if m in sys.modules], [m for m in slow if m in sys.modules]\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
