"""The estimator's measurement range check (pure: no node): the one-comparison fast path
(``RangeCheck.within``) never lets through what the per-field check (``beyond``) refuses."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from flexlink_estimation.node.ranges import Limit, RangeCheck, beyond
from flexlink_msgs_py.codec.cdr import JointSample
from fuzz_strategies import FUZZ

NAMES = ["joint1", "joint2"]
BOUNDS = (1e3, 1e4, (100.0, 50.0))  # angle, rate, a torque limit per joint
FIELDS = ("position", "velocity", "effort")
CHECK = RangeCheck(
    NAMES, [Limit(f, f"f{i}", b, "u", f"b{i}") for i, (f, b) in enumerate(zip(FIELDS, BOUNDS, strict=True))]
)
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e3, -1e3, 1e4, 100.0, 50.0, 50.000001, 1e308, -0.0]),
)
ARRAYS = st.lists(VALUES, min_size=2, max_size=2).map(np.array)


def _checks(sample: JointSample) -> tuple:
    fields = (sample.position, sample.velocity, sample.effort)
    return tuple((f"f{i}", v, b, "u", f"b{i}") for i, (v, b) in enumerate(zip(fields, BOUNDS, strict=True)))


@FUZZ
@given(ARRAYS, ARRAYS, st.one_of(st.none(), ARRAYS, st.just(np.zeros(0))))
def test_the_fast_check_passes_only_what_the_full_check_passes(position, velocity, effort):
    sample = JointSample(0, position, velocity, effort)
    within = CHECK.within(sample)
    full = beyond(NAMES, _checks(sample))
    assert CHECK.problem(sample) == full  # the same verdict and words, fast or not
    if within:
        assert full is None
    finite = effort is not None and len(effort) == 2 and np.all(np.isfinite([*position, *velocity, *effort]))
    if finite and full is None:
        assert within  # and a finite sample the full check passes is passed quickly


def test_the_fast_check_uses_each_joints_own_bound():
    check = CHECK.within
    assert check(JointSample(0, np.array([1e3, -1e3]), np.array([0.0, 1e4]), np.array([100.0, -50.0])))
    assert not check(JointSample(0, np.zeros(2), np.zeros(2), np.array([0.0, 50.5])))
    assert not check(JointSample(0, np.zeros(2), np.zeros(2), None))  # the full check decides
