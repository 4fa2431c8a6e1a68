"""Output-error identification against a known truth (the pure simulator's recordings,
no ROS): the perturbed parameters come back within their standard errors, the noise
floor is the noise, and every request that cannot give a fit is refused with its reason.
The same fit through the real suite and its bags: tests/scripts/test_identify.py."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexlink_sim.model.dynamics import build_model
from flexlink_sim.model.params import RobotParams, load_preset
from flexlink_sim.simulation import identification as ident
from flexlink_sim.simulation.identification import (
    FreeParameter,
    IdentificationError,
    NotConvergedError,
    Recording,
    UnidentifiableError,
    identify,
    noise_floor,
    validate,
    with_free,
)
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

DT = 1e-3
NOISE = 1e-3
FREE = ["link_flexural_rigidity", "modal_damping_ratio", "payload_mass", "hub_inertia[0]"]


def perturbed(p: RobotParams) -> RobotParams:
    """deluca's truth of issue 36: EI +15 %, ζ ×2, payload −20 %, hub 1 +10 %."""
    free = [FreeParameter.parse(k, p) for k in FREE]
    return with_free(p, free, [1.15, 2.0, 0.8, 1.1])


def record(params: RobotParams, seconds: float, seed: int, amplitude=(0.3, 0.03), noise=NOISE) -> Recording:
    """A multisine torque (0.2–4 Hz) on a PD hold, through the simulator, measured with
    noise: what the excitation experiment records."""
    model = build_model(params)
    n, N = model.n_links, model.n_coordinates
    gauges = tuple((i, 0.0) for i in range(n))
    sigma = np.full(n, noise)
    config = SimConfig(
        dt=DT,
        x0=np.zeros(2 * N),
        max_effort=np.full(n, 100.0),
        gauges=gauges,
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise(sigma, sigma, sigma, sigma),
        seed=seed,
    )
    sim = Simulator(model, config)
    rng = np.random.default_rng(seed)
    f = np.arange(0.2, 4.01, 0.1)
    phase = rng.uniform(0, 2 * np.pi, (n, f.size))
    a = np.asarray(amplitude, dtype=float)[:, None] / np.sqrt(f.size / 2)
    kp, kd = np.array([1.9, 0.3])[:n], np.array([1.5, 0.04])[:n]
    K = round(seconds / DT)
    rows = {"theta": [], "theta_dot": [], "strain": [], "effort": []}
    m = sim.measure()
    for k in range(K + 1):
        rows["theta"].append(m.position)
        rows["theta_dot"].append(m.velocity)
        rows["strain"].append(m.strain)
        rows["effort"].append(sim.applied_effort.copy())
        if k == K:
            break
        u = (a * np.sin(2 * np.pi * f * k * DT + phase)).sum(axis=1)
        sim.step(-kp * m.position - kd * m.velocity + u)
        m = sim.measure()
    arrays = {key: np.array(v) for key, v in rows.items()}
    return Recording(
        np.arange(K + 1) * DT,
        arrays["theta"],
        arrays["theta_dot"],
        arrays["effort"],
        arrays["strain"],
        gauges,
    )


@pytest.fixture(scope="module")
def deluca() -> RobotParams:
    return load_preset("deluca")


@pytest.fixture(scope="module")
def truth_recording(deluca) -> Recording:
    return record(perturbed(deluca), 5.0, seed=3)


@pytest.fixture(scope="module")
def fitted(deluca, truth_recording) -> ident.Identification:
    return identify(truth_recording, deluca, FREE)


def test_the_truth_comes_back_within_three_standard_errors(deluca, fitted):
    truth = perturbed(deluca)
    want = {
        "link_flexural_rigidity": [link.flexural_rigidity for link in truth.links],
        "modal_damping_ratio": [link.damping_ratio for link in truth.links],
        "payload_mass": [truth.payload_mass],
        "hub_inertia[0]": [truth.hub_inertia[0]],
    }
    for e in fitted.estimates:
        for value, se, true in zip(e.value, e.standard_error, want[e.name], strict=True):
            assert abs(value - true) <= 3.0 * se, (e.name, value, se, true)
            assert abs(value - true) <= 0.01 * true, e.name
    assert fitted.params.payload_mass == fitted.estimates[2].value[0]
    # what is left is the noise: each channel's RMS at its noise floor, which is the noise
    np.testing.assert_allclose(fitted.rms, NOISE, rtol=0.1)
    assert np.all(fitted.rms_start > 3 * fitted.rms)
    assert fitted.correlation.shape == (4, 4)
    np.testing.assert_allclose(np.diag(fitted.correlation), 1.0)
    assert fitted.rollouts >= 1 + 9  # the start's check and one batch at least


def test_the_fitted_model_predicts_a_run_it_was_not_fitted_to(deluca, fitted):
    other = record(perturbed(deluca), 5.0, seed=4)
    assert np.all(validate(other, fitted.params).ratio < 1.2)
    assert np.max(validate(other, deluca).ratio) > 5.0


def test_the_noise_floor_of_white_noise_on_a_smooth_signal_is_its_sigma():
    rng = np.random.default_rng(5)
    t = np.arange(0, 20, DT)
    y = np.column_stack([np.sin(2 * np.pi * 2.0 * t), 0.1 * np.sin(2 * np.pi * 16.0 * t)])
    sigma = np.array([1e-3, 2e-4])
    floor = noise_floor(y + sigma * rng.standard_normal(y.shape))
    np.testing.assert_allclose(floor, sigma, rtol=0.03)


def test_a_tied_key_scales_every_entry_and_an_index_one(deluca):
    tied = FreeParameter.parse("link_flexural_rigidity", deluca)
    one = FreeParameter.parse(" hub_inertia [1] ", deluca)
    p = with_free(deluca, [tied, one], [1.2, 0.5])
    assert [link.flexural_rigidity for link in p.links] == [1.2, 1.2]
    assert p.hub_inertia == (0.1, 0.05)
    assert one.name == "hub_inertia[1]"
    assert tied.name == "link_flexural_rigidity"
    # clipped to the key's valid range
    assert (
        with_free(deluca, [FreeParameter.parse("modal_damping_ratio", deluca)], [1e3]).links[0].damping_ratio
        == 0.99
    )


@pytest.mark.parametrize(
    ("free", "message"),
    [
        (["link_length"], "link_length: not a parameter the fit can free"),
        (["hub_inertia[2]"], r"hub_inertia\[2\]: the arm has 2 entries"),
        (["payload_mass[0]"], "a single value, it takes no index"),
        (["EI!"], "a free parameter is KEY or KEY"),
        (["link_flexural_rigidity", "link_flexural_rigidity[1]"], "free a parameter once"),
        ([], "name one parameter at least"),
    ],
)
def test_a_request_the_fit_cannot_take_is_refused(deluca, truth_recording, free, message):
    with pytest.raises(IdentificationError, match=message):
        identify(truth_recording, deluca, free)


def test_a_start_value_of_zero_is_refused():
    single = load_preset("single")  # no payload
    rec = record(single, 0.2, seed=1, amplitude=(0.02,))
    with pytest.raises(IdentificationError, match="payload_mass: its start value is 0"):
        identify(rec, single, ["payload_mass"])


def test_the_book_model_and_a_recording_of_another_arm_are_refused(deluca, truth_recording):
    with pytest.raises(IdentificationError, match="constant-inertia model has no physical parameters"):
        identify(truth_recording, load_preset("book"), ["hub_inertia"])
    with pytest.raises(IdentificationError, match="the recording has 2 joints, the arm 1"):
        identify(truth_recording, load_preset("single"), ["hub_inertia"])
    off = dataclasses.replace(truth_recording, gauges=((0, 0.0), (1, 0.9)))
    with pytest.raises(IdentificationError, match="not on the arm"):
        identify(off, deluca, ["hub_inertia"])


def test_a_recording_with_a_gap_or_junk_is_refused(truth_recording):
    r = truth_recording
    t = r.t.copy()
    t[100:] += 0.05
    with pytest.raises(IdentificationError, match=r"a gap of 0\.051 s at t = 0\.099 s"):
        dataclasses.replace(r, t=t)
    bad = r.theta.copy()
    bad[7, 1] = np.nan
    with pytest.raises(IdentificationError, match="theta has values that are not finite"):
        dataclasses.replace(r, theta=bad)
    with pytest.raises(IdentificationError, match="effort must be"):
        dataclasses.replace(r, effort=r.effort[:, :1])


def test_an_arm_that_was_not_excited_identifies_nothing(deluca):
    rest = record(deluca, 1.0, seed=1, amplitude=(0.0, 0.0), noise=0.0)
    with pytest.raises(UnidentifiableError, match="was the arm excited") as info:
        identify(rest, deluca, ["link_flexural_rigidity", "payload_mass"])
    assert info.value.names == ("link_flexural_rigidity", "payload_mass")


def test_parameters_that_move_the_outputs_alike_are_named():
    """Two columns of the Jacobian along one direction: the pair is named, not a third."""
    rng = np.random.default_rng(6)
    a, c = rng.normal(size=200), rng.normal(size=200)
    J = np.column_stack([a, 3.0 * a * (1 + 1e-12), c])
    with pytest.raises(UnidentifiableError, match="cannot be told apart") as info:
        ident._check_identifiable(J, ["x", "y", "z"])
    assert info.value.names == ("x", "y")
    assert ident._check_identifiable(np.column_stack([a, c]), ["x", "z"]) < 10.0


def test_a_fit_out_of_evaluations_says_what_it_reached(deluca, truth_recording):
    with pytest.raises(NotConvergedError, match="did not converge in 1 evaluations") as info:
        identify(truth_recording, deluca, FREE, max_evaluations=1)
    assert set(info.value.reached) == set(FREE)
