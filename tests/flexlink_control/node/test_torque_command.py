"""From joined inputs to one saturated command: the newest sample per stamp, and a law
that fails gives zero torque with the reason (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_control.node.torque_command import InputTracker, command_torque


@dataclass
class Half:
    position: np.ndarray
    velocity: np.ndarray


class Fixed:
    inputs = frozenset({"state"})

    def __init__(self, tau: list[float] | Exception):
        self.tau = tau

    def reset(self) -> None:
        pass

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if isinstance(self.tau, Exception):
            raise self.tau
        return ControlOutput(np.array(self.tau))


SAMPLE = Sample(0.0, np.zeros(2), np.zeros(2))
REF = Reference.setpoint(np.zeros(2))
LIMIT = np.array([1.0, 2.0])


def test_the_torque_is_clipped_and_saturation_reported():
    cmd = command_torque(Fixed([5.0, -1.0]), SAMPLE, REF, LIMIT)
    assert list(cmd.tau) == [1.0, -1.0]
    assert cmd.saturated
    assert cmd.error is None
    assert not command_torque(Fixed([0.5, 0.5]), SAMPLE, REF, LIMIT).saturated


def test_a_failing_or_non_finite_law_commands_zero_torque_with_the_reason():
    for law, why in (
        (Fixed([np.nan, 0.0]), "non-finite torque"),
        (Fixed(LawError("needs the full state")), "needs the full state"),
        (Fixed(np.linalg.LinAlgError("singular")), "singular"),
    ):
        cmd = command_torque(law, SAMPLE, REF, LIMIT)
        assert list(cmd.tau) == [0.0, 0.0]
        assert why in (cmd.error or "")


def test_a_bug_in_a_law_is_not_hidden():
    try:
        command_torque(Fixed(KeyError("bug")), SAMPLE, REF, LIMIT)
    except KeyError:
        return
    raise AssertionError("a KeyError in the law must propagate")


def test_the_tracker_keeps_the_newest_complete_sample_and_drops_older_stamps():
    tracker = InputTracker(("joints", "strain"), n_joints=2)
    half = Half(np.array([0.1, 0.2]), np.array([0.0, 0.0]))
    strain = Half(np.array([3.0, 4.0]), np.zeros(2))
    assert tracker.offer("joints", 2_000, half) is None
    latest = tracker.offer("strain", 2_000, strain)
    assert latest is not None
    stamp, sample = latest
    assert stamp == 2_000
    assert sample.t == 2_000 * 1e-9  # the stamp in seconds, as the law sees it
    assert list(sample.theta) == [0.1, 0.2]
    assert list(sample.strain) == [3.0, 4.0]
    assert tracker.offer("joints", 1_000, half) is None  # older than the newest: dropped
    assert tracker.offer("joints", 2_000, half) is None  # a duplicate: one answer per stamp
    assert tracker.holds_anything
    tracker.forget()
    assert not tracker.holds_anything


def test_a_full_state_sample_splits_the_joints_off():
    tracker = InputTracker(("state",), n_joints=2)
    q, qd = np.arange(6.0), np.arange(6.0) + 10
    _, sample = tracker.offer("state", 5, Half(q, qd)) or (0, None)
    assert sample is not None
    assert list(sample.theta) == [0.0, 1.0]
    assert list(sample.theta_dot) == [10.0, 11.0]
    assert sample.q is q
