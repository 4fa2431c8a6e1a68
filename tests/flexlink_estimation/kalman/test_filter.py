"""The Kalman filter: consistency (NEES), convergence on the simulated arm, validation."""

import warnings

import numpy as np
import pytest
from scipy.stats import chi2

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig, FilterError, continuous_model
from flexlink_sim import build_model, load_preset
from flexlink_sim.model.dynamics import NonPhysicalModelWarning
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator


def model_of(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        return build_model(load_preset(name))


def test_book_continuous_model_is_the_corrected_5_82():
    """A = [[0, I], [[0, −N12 K], [0, −N12 D]]; [[0, −N22 K], [0, −N22 D]]], B τ = [0; N11; N21] τ."""
    model = model_of("book")
    A, B = continuous_model(model, np.zeros(6))
    N = np.linalg.inv(model.mass_matrix(np.zeros(6)))
    K, D = model.stiffness[2:, 2:], model.damping[2:, 2:]
    np.testing.assert_allclose(A[:6, 6:], np.eye(6))
    np.testing.assert_allclose(A[6:8, 2:6], -N[:2, 2:] @ K, atol=1e-14)
    np.testing.assert_allclose(A[6:8, 8:12], -N[:2, 2:] @ D, atol=1e-14)
    np.testing.assert_allclose(A[8:, 2:6], -N[2:, 2:] @ K, atol=1e-14)
    np.testing.assert_allclose(A[:, :2], 0.0)
    np.testing.assert_allclose((B @ model.input_matrix)[6:8], N[:2, :2], atol=1e-14)  # N11
    np.testing.assert_allclose((B @ model.input_matrix)[8:], N[2:, :2], atol=1e-14)  # N21


def test_nees_is_consistent_with_the_filter_covariance():
    """Bar-Shalom's test: the run-averaged NEES lies in the 95 % chi-square interval at
    ≥ 90 % of the steps, for the filter driven by data from its own (book) model."""
    model = model_of("book")
    runs, steps = 20, 600
    config = FilterConfig(dt=1e-3, q_theta=1e-2, q_v=1e-2, r_position=1e-3, r_velocity=1e-2)
    nees = np.zeros((runs, steps))
    for r in range(runs):
        rng = np.random.default_rng(100 + r)
        kf = ArmKalmanFilter(model, config)
        F, _, Q = kf.discrete_model(np.zeros(6))
        x = rng.multivariate_normal(np.zeros(12), kf.P)
        sq = np.sqrt(np.diag(Q))
        sr = np.sqrt(np.diag(kf.kf.R))
        for k in range(steps):
            x = F @ x + sq * rng.standard_normal(12)
            kf.predict(np.zeros(2))
            kf.update(kf.H @ x + sr * rng.standard_normal(kf.dim_z))
            e = x - kf.x
            nees[r, k] = e @ np.linalg.solve(kf.P, e)
    mean = nees.mean(axis=0)[50:]
    lo, hi = chi2.ppf([0.025, 0.975], runs * 12) / runs
    assert np.mean((mean > lo) & (mean < hi)) >= 0.9, (mean.mean(), lo, hi)


def run_closed_loop(preset, config_kw, disturbance=0.0, seconds=8.0, theta_d=(1.0, 1.4)):
    model = model_of(preset)
    gauges = ((0, 0.0), (1, 0.0))
    sim = Simulator(
        model,
        SimConfig(
            dt=1e-3,
            x0=np.zeros(12),
            max_effort=np.full(2, 1e3),
            gauges=gauges,
            disturbance=Disturbance(
                np.zeros(2), np.full(2, disturbance), np.ones(2), np.zeros(2), np.zeros(2)
            ),
            noise=MeasurementNoise(np.full(2, 1e-3), np.full(2, 1e-3), np.full(2, 1e-3), np.full(2, 1e-2)),
            seed=3,
        ),
    )
    kf = ArmKalmanFilter(model, FilterConfig(dt=1e-3, gauges=gauges, **config_kw))
    gains = InverseDynamicsGains(np.array([10.5, 15.5]), np.array([10.9, 15.0]))
    z = np.zeros(2)
    err, ref = [], []
    for k in range(int(seconds / 1e-3)):
        m = sim.measure()
        if k:
            kf.predict(sim.applied_effort)
        kf.update(kf.measurement(m.position, m.velocity, m.strain, m.strain_rate))
        if k * 1e-3 >= 3.0:
            err.append(kf.x[2:6] - sim.x[2:6])
            ref.append(sim.x[2:6].copy())
        sim.step(inverse_dynamics_torque(model, sim.x[:6], sim.x[6:], np.array(theta_d), z, z, gains))
    return float(np.linalg.norm(err) / np.linalg.norm(ref)), kf


@pytest.mark.parametrize("discretisation", ["tustin", "zoh"])
def test_both_discretisations_converge_on_the_simulated_book_arm(discretisation):
    rel, kf = run_closed_loop("book", {"discretisation": discretisation})
    assert rel < 0.02
    assert np.isfinite(kf.nis)


def test_disturbance_states_explain_the_seeds_0_3_cos_t():
    """The plain filter (5.81-5.85) cannot explain the unmodelled 0.3 cos t; with
    random-walk torque states it tracks the modes and the disturbance itself."""
    plain, _ = run_closed_loop("book", {}, disturbance=0.3)
    augmented, kf = run_closed_loop("book", {"disturbance_states": True}, disturbance=0.3)
    assert plain > 0.5
    assert augmented < 0.05
    t = 8.0 - 1e-3
    np.testing.assert_allclose(kf.disturbance, 0.3 * np.cos(t) * np.ones(2), atol=0.05)


def test_deluca_filter_on_frozen_inertia_linearisation_tracks_the_modes():
    rel, _ = run_closed_loop("deluca", {}, theta_d=(0.2, 0.3), seconds=6.0)
    assert rel < 0.01


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"dt": 0.0}, "dt"),
        ({"discretisation": "euler"}, "discretisation"),
        ({"measurements": "joints+strain"}, "gauges"),
        ({"r_position": 0.0}, "r_position"),
        ({"q_v": -1.0}, "q_v"),
        ({"p0_v": float("nan")}, "p0_v"),
    ],
)
def test_configuration_errors_are_caught(kw, message):
    with pytest.raises(FilterError, match=message):
        ArmKalmanFilter(model_of("book"), FilterConfig(**{"dt": 1e-3, **kw}))


def test_measurement_errors_are_caught_and_the_gate_rejects_outliers():
    kf = ArmKalmanFilter(model_of("book"), FilterConfig(dt=1e-3, gate=chi2.ppf(0.999, 4)))
    with pytest.raises(FilterError, match="4 entries"):
        kf.update(np.zeros(3))
    with pytest.raises(FilterError, match="not finite"):
        kf.update(np.array([0.0, np.nan, 0.0, 0.0]))
    assert kf.update(np.zeros(4))
    before = kf.x.copy()
    assert not kf.update(np.array([5.0, 0.0, 0.0, 0.0]))  # 5 rad jump: NIS far beyond the gate
    assert kf.rejected == 1
    np.testing.assert_array_equal(kf.x, before)


def test_a_prediction_from_an_absurd_estimate_is_a_filter_error_not_a_crash():
    """Seen through ROS: deluca's closed loop diverged, the estimate reached v ~ 1e60 and
    M(q) turned singular inside predict; the node must get a FilterError it can handle."""
    kf = ArmKalmanFilter(model_of("deluca"), FilterConfig(dt=1e-3))
    x = kf.x.copy()
    x[:6] = [-3.09e60, 8.13e54, -7.43e61, -7.00e61, 6.12e88, 1.89e88]  # the last one before the crash
    kf.reset(x)
    with pytest.raises(FilterError, match="prediction"):
        kf.predict(np.zeros(2))


def test_relinearising_beats_a_frozen_linearisation_on_a_large_deluca_motion():
    """The documented choice (docs/estimation.md): re-evaluating A(q̂), B(q̂) each step."""
    relinearised, _ = run_closed_loop("deluca", {"relinearise": True}, theta_d=(0.8, 1.2), seconds=6.0)
    frozen, _ = run_closed_loop("deluca", {"relinearise": False}, theta_d=(0.8, 1.2), seconds=6.0)
    assert relinearised < 0.1 * frozen


def test_zoh_of_a_damped_oscillator_matches_its_closed_form():
    """ẍ = −ω²x − 2ζω ẋ + u: A_d = e^(A dt) and B_d = A⁻¹(A_d − I)B in closed form."""
    from flexlink_estimation.kalman.filter import zoh

    w, z, dt = 40.0, 0.05, 2e-3
    A = np.array([[0.0, 1.0], [-(w**2), -2 * z * w]])
    B = np.array([[0.0], [1.0]])
    wd, s = w * np.sqrt(1 - z**2), -z * w
    c, n = np.cos(wd * dt), np.sin(wd * dt)
    e = np.exp(s * dt)
    Ad_exact = e * np.array([[c - s * n / wd, n / wd], [-(w**2) * n / wd, c + s * n / wd]])
    Bd_exact = np.linalg.solve(A, (Ad_exact - np.eye(2)) @ B)
    Ad, Bd = zoh(A, B, dt)
    np.testing.assert_allclose(Ad, Ad_exact, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, Bd_exact, rtol=1e-10, atol=1e-16)


@pytest.mark.parametrize(("ours", "method"), [("zoh", "zoh"), ("tustin", "bilinear")])
def test_the_discretisations_equal_scipys(ours, method):
    """:func:`zoh` and :func:`tustin` against ``scipy.signal.cont2discrete`` (which the
    filter no longer imports: its import was 0.9 s of the estimator's start-up)."""
    from scipy.signal import cont2discrete

    from flexlink_estimation.kalman import filter as kalman_filter

    A, B = continuous_model(model_of("deluca"), np.array([0.3, -0.5, 0.01, 0.0, 0.005, 0.0]))
    Ad, Bd = getattr(kalman_filter, ours)(A, B, 1e-3)
    Ad_ref, Bd_ref, *_ = cont2discrete((A, B, np.eye(12), np.zeros((12, 6))), 1e-3, method=method)
    np.testing.assert_allclose(Ad, Ad_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-16)
