"""The stamp rule every input-checking node applies (flexlink_msgs_py.runtime.stamps)."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.runtime.stamps import FutureStamps

S = 1_000_000_000


def test_a_stamp_up_to_the_lead_ahead_is_taken_and_beyond_it_refused_and_counted():
    guard = FutureStamps(1.0)
    assert guard.ahead_s(10 * S, 10 * S) is None
    assert guard.ahead_s(11 * S, 10 * S) is None  # exactly the lead
    assert guard.ahead_s(0, 10 * S) is None  # the past is the stream's business
    assert guard.ahead_s(11 * S + 1, 10 * S) == pytest.approx(1.0 + 1e-9)
    assert guard.ahead_s(2_147_483_000 * S, 10 * S) == pytest.approx(2_147_482_990)
    assert guard.refused == 2
    assert guard.ahead_s(10 * S, 10 * S) is None  # a refusal leaves nothing behind


def test_refusals_are_said_at_most_once_a_period():
    guard = FutureStamps(1.0, warn_every_s=1.0)
    assert guard.warn_due(5.0)
    assert not guard.warn_due(5.5)
    assert guard.warn_due(6.0)


def test_the_lead_must_be_positive():
    with pytest.raises(ValueError, match="max_lead_s"):
        FutureStamps(0.0)
