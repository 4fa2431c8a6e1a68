"""The exact-time join: a set goes out once every kind of one stamp is in, in any order."""

from __future__ import annotations

import pytest

from flexlink_msgs_py.runtime.stamp_join import StampJoin


def test_one_kind_is_complete_at_once():
    join: StampJoin[str] = StampJoin(("joints",), 10)
    assert join.offer("joints", 5, "a") == {"joints": "a"}
    assert len(join) == 0


@pytest.mark.parametrize("first", ["joints", "strain"])
def test_two_kinds_join_by_stamp_in_either_order(first):
    second = "strain" if first == "joints" else "joints"
    join: StampJoin[str] = StampJoin(("joints", "strain"), 10)
    assert join.offer(first, 7, first) is None
    assert join.offer(second, 6, second) is None  # another stamp: no set
    assert join.offer(second, 7, second) == {"joints": "joints", "strain": "strain"}
    assert len(join) == 0  # the older half of 6 cannot be completed in order: dropped with the set


def test_a_stamp_may_complete_again_as_a_lockstep_re_send_does():
    join: StampJoin[int] = StampJoin(("joints", "strain"), 10)
    join.offer("joints", 1, 1)
    assert join.offer("strain", 1, 2) is not None
    join.offer("joints", 1, 1)
    assert join.offer("strain", 1, 2) == {"joints": 1, "strain": 2}


def test_a_half_whose_partner_never_comes_is_dropped_and_counted():
    join: StampJoin[int] = StampJoin(("joints", "strain"), 3)
    for k in range(5):
        join.offer("joints", k, k)
    assert join.pending_stamps("joints") == [2, 3, 4]
    assert join.dropped == 2


def test_a_time_jump_drops_the_far_halves():
    join: StampJoin[int] = StampJoin(("joints", "strain"), 100)
    join.offer("joints", 1_000, 0)
    join.offer("strain", 5_000_000, 0)
    assert join.drop_far_from(5_000_100, window=1_000) == 1
    assert not join.pending("joints", 1_000)
    assert join.pending("strain", 5_000_000)
    join.clear()
    assert len(join) == 0


def test_nonsense_arguments_are_refused():
    with pytest.raises(ValueError, match="at least one kind"):
        StampJoin((), 3)
