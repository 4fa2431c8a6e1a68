"""The estimator's stream tracking: duplicates, backwards stamps, bridged and long gaps."""

from __future__ import annotations

from flexlink_estimation.node.stream import Action, MeasurementStream

MS = 1_000_000


def stream() -> MeasurementStream:
    return MeasurementStream(dt_ns=MS, max_bridged=100)


def test_the_first_stamp_restarts_and_the_next_predicts_once():
    s = stream()
    assert s.classify(0).action is Action.RESTART
    s.stepped(0)
    step = s.classify(MS)
    assert (step.action, step.periods, step.jump) == (Action.PREDICT, 1, None)


def test_a_repeated_stamp_is_a_duplicate_and_is_counted():
    s = stream()
    s.stepped(5 * MS)
    assert s.classify(5 * MS).action is Action.DUPLICATE
    assert s.duplicates == 1


def test_a_gap_of_up_to_100_periods_is_bridged_and_a_longer_one_restarts():
    s = stream()
    s.stepped(0)
    assert s.classify(100 * MS).periods == 100
    step = s.classify(101 * MS)
    assert step.action is Action.RESTART
    assert step.jump == "gap of 101 periods: filter reset"
    assert not step.backwards
    assert s.time_jumps == 1


def test_a_stamp_going_backwards_restarts_and_says_so():
    s = stream()
    s.stepped(10 * MS)
    step = s.classify(9 * MS)
    assert (step.action, step.backwards) == (Action.RESTART, True)
    assert step.jump == "time went backwards: filter reset"


def test_a_clock_jump_counts_only_when_something_was_built_on_the_old_time():
    s = stream()
    assert not s.clock_jumped(had_pending=False)
    assert s.clock_jumped(had_pending=True)
    s.stepped(3 * MS)
    assert s.clock_jumped(had_pending=False)
    assert s.last_stamp is None
    assert s.time_jumps == 2
