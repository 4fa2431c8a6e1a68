"""The identification excitation: its spectrum (lines, joints orthogonal, RMS), its
fade-in and its PD hold, against their definitions (no ROS)."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_control.laws import plugins
from flexlink_control.laws.excitation import Excitation, ExcitationGains, multisine_lines
from flexlink_control.laws.protocol import Reference, Sample


def gains(**changes):
    base = {
        "amplitude": np.array([0.3, 0.03]),
        "f_min": 0.2,
        "f_max": 4.0,
        "line_spacing": 0.1,
        "seed": 1,
        "ramp": 1.0,
        "kp": np.array([1.9, 0.3]),
        "kd": np.array([1.5, 0.08]),
    }
    return ExcitationGains(**{**base, **changes})


def signal(law: Excitation, t: np.ndarray) -> np.ndarray:
    return np.array([law.signal(s) for s in t])


def test_it_is_a_plugin_of_this_package():
    assert plugins.get("excitation").package == "flexlink_control"
    assert plugins.get("excitation").inputs == {"joints"}


def test_the_lines_are_the_multiples_of_the_spacing_in_the_band():
    np.testing.assert_allclose(multisine_lines(0.2, 1.0, 0.1), [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    np.testing.assert_allclose(multisine_lines(0.25, 0.61, 0.1), [0.3, 0.4, 0.5, 0.6])


def test_each_joint_has_its_own_lines_and_its_rms_over_one_period():
    """Over the period 1/spacing (10 s): the RMS is the amplitude, the joints' signals are
    orthogonal, and each joint's spectrum holds its lines only, every n-th of the band."""
    law = Excitation(gains(ramp=0.0))
    t = np.arange(0, 10.0, 1e-3)
    u = signal(law, t)
    np.testing.assert_allclose(np.sqrt(np.mean(u**2, axis=0)), [0.3, 0.03], rtol=1e-9)
    assert abs(np.mean(u[:, 0] * u[:, 1])) < 1e-12
    spectrum = np.abs(np.fft.rfft(u, axis=0)) / t.size
    freqs = np.fft.rfftfreq(t.size, 1e-3)
    band = multisine_lines(0.2, 4.0, 0.1)
    for i in range(2):
        lit = freqs[spectrum[:, i] > 1e-6]
        np.testing.assert_allclose(lit, band[i::2], atol=1e-9)


def test_another_seed_is_another_signal_with_the_same_spectrum():
    t = np.arange(0, 10.0, 1e-3)
    a, b = signal(Excitation(gains(ramp=0.0)), t), signal(Excitation(gains(ramp=0.0, seed=2)), t)
    assert np.max(np.abs(a - b)) > 0.1
    np.testing.assert_allclose(
        np.abs(np.fft.rfft(a, axis=0)), np.abs(np.fft.rfft(b, axis=0)), rtol=1e-6, atol=1e-6
    )


def test_the_signal_fades_in_and_starts_at_the_first_sample():
    """Zero torque at the first sample, the full signal after ``ramp``; a reset starts
    the signal again."""
    law = Excitation(gains(ramp=0.5))
    ref = Reference.setpoint(np.zeros(2))
    still = Sample(3.0, np.zeros(2), np.zeros(2))
    np.testing.assert_array_equal(law.compute(still, ref).tau, np.zeros(2))
    later = law.compute(Sample(3.7, np.zeros(2), np.zeros(2)), ref)
    np.testing.assert_allclose(later.tau, Excitation(gains(ramp=0.0)).signal(0.7), rtol=1e-12)
    law.reset()
    np.testing.assert_array_equal(law.compute(Sample(9.0, np.zeros(2), np.zeros(2)), ref).tau, np.zeros(2))
    half = Excitation(gains(ramp=0.5))
    np.testing.assert_allclose(half.signal(0.25), 0.5 * Excitation(gains(ramp=0.0)).signal(0.25), rtol=1e-12)


def test_the_pd_holds_the_set_point():
    law = Excitation(gains(amplitude=np.zeros(2)))
    sample = Sample(0.0, np.array([0.1, -0.2]), np.array([0.3, 0.0]))
    ref = Reference(np.array([0.2, 0.1]), np.array([0.0, 0.1]), np.zeros(2))
    out = law.compute(sample, ref)
    np.testing.assert_allclose(out.tau, [1.9 * 0.1 + 1.5 * -0.3, 0.3 * 0.3 + 0.08 * 0.1], rtol=1e-12)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"f_min": 5.0}, "f_min must be below f_max"),
        ({"f_min": 0.2, "f_max": 0.25}, "each joint needs one at least"),
        ({"line_spacing": 1e-3, "f_max": 100.0}, "at most"),
        ({"kd": np.array([1.0])}, "must be \\(n,\\) alike"),
    ],
)
def test_bad_gains_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        gains(**changes)
