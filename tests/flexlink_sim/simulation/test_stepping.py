"""When the simulator steps: the real-time hold, watchdog and timing figures, and the
lockstep protocol with its re-send, on explicit times (no ROS, no wall clock)."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_estimation.node.stream import MeasurementStream
from flexlink_sim.simulation.stepping import (
    LockstepAction,
    LockstepStepping,
    RealTimeStamps,
    RealTimeStepping,
    WatchdogEvent,
)

DT = 1e-3


def test_the_first_tick_only_publishes_and_no_controller_means_zero_torque_without_a_trip():
    rt = RealTimeStepping(2, DT, command_timeout=0.05)
    assert not rt.started
    assert rt.on_tick(0.0).tau is None
    assert rt.started
    tick = rt.on_tick(DT)
    assert list(tick.tau) == [0.0, 0.0]
    assert tick.event is None
    assert rt.commanded_steps == 0  # nothing to be late for yet


def test_the_newest_command_is_held_and_the_watchdog_trips_then_recovers():
    rt = RealTimeStepping(2, DT, command_timeout=0.05)
    rt.on_tick(0.0)
    rt.on_command(np.array([1.0, 2.0]), 0.0005)
    assert list(rt.on_tick(DT).tau) == [1.0, 2.0]
    assert list(rt.on_tick(0.0505).tau) == [1.0, 2.0]  # 50 ms old: still fresh
    tripped = rt.on_tick(0.0506)
    assert tripped.event is WatchdogEvent.TRIPPED
    assert list(tripped.tau) == [0.0, 0.0]
    assert rt.on_tick(0.0516).event is None  # tripped once, not every tick
    assert rt.watchdog_trips == 1
    rt.on_command(np.array([3.0, 4.0]), 0.052)
    back = rt.on_tick(0.0526)
    assert back.event is WatchdogEvent.RECOVERED
    assert list(back.tau) == [3.0, 4.0]
    assert not rt.watchdog_tripped


def test_a_step_is_late_when_no_command_came_since_its_state_went_out():
    rt = RealTimeStepping(1, DT, command_timeout=1.0)
    rt.on_tick(0.0)
    rt.on_published(0.0)
    rt.on_command(np.array([1.0]), 0.0002)  # answers step 0 after 200 µs
    rt.on_tick(DT)
    rt.on_published(DT)
    rt.on_tick(2 * DT)  # step 1 had no answer
    rt.on_published(2 * DT)
    assert (rt.late_commands, rt.commanded_steps) == (1, 2)
    assert rt.latency.count == 1
    assert rt.latency.max_s == pytest.approx(0.0002)
    late, p99 = rt.take_window()
    assert late == 1
    assert p99 == pytest.approx(0.0002)
    assert rt.take_window() == (0, None)  # a new window


def test_missed_periods_count_the_ticks_that_never_came():
    rt = RealTimeStepping(1, DT, command_timeout=1.0)
    rt.on_tick(0.0)
    rt.on_tick(0.0012)  # late but within 1.5 periods: not a miss
    rt.on_tick(0.0052)  # 4 ms after the last: 3 periods missed
    assert rt.missed_periods == 3


def test_lockstep_starts_once_a_commander_and_the_subscribers_are_matched():
    ls = LockstepStepping(resend_after=1.0)
    assert not ls.try_start(commanders=0, subscribers_matched=True)
    assert not ls.try_start(commanders=1, subscribers_matched=False)
    assert ls.try_start(commanders=1, subscribers_matched=True)
    assert not ls.try_start(commanders=1, subscribers_matched=True)  # once


def test_lockstep_waits_for_every_command_publisher_of_the_suite():
    ls = LockstepStepping(resend_after=1.0, commanders=2)
    assert not ls.try_start(commanders=1, subscribers_matched=True)  # the standby one only
    assert ls.try_start(commanders=2, subscribers_matched=True)


def test_each_step_takes_one_answer_and_the_last_answer_finishes():
    ls = LockstepStepping(resend_after=0.0)
    ls.try_start(1, True)
    assert ls.on_command() is LockstepAction.IGNORE  # nothing out yet
    ls.on_published(0.0)
    assert ls.on_command() is LockstepAction.ADVANCE
    assert ls.on_command() is LockstepAction.IGNORE  # a second answer to the same step
    ls.on_published(0.001, last=True)
    assert ls.on_command() is LockstepAction.FINISH
    assert ls.unexpected_commands == 2


def test_an_unanswered_step_is_re_sent_every_resend_after_seconds_and_never_when_off():
    ls = LockstepStepping(resend_after=1.0)
    ls.try_start(1, True)
    ls.on_published(10.0)
    assert not ls.resend_due(10.9)
    assert ls.resend_due(11.0)
    assert not ls.resend_due(11.5)  # the clock restarts at a re-send
    assert ls.resend_due(12.0)
    ls.on_command()
    assert not ls.resend_due(20.0)  # answered
    assert ls.resends == 2
    off = LockstepStepping(resend_after=0.0)
    off.try_start(1, True)
    off.on_published(0.0)
    assert not off.resend_due(100.0)


def test_a_stamped_command_is_timed_exactly_and_an_older_one_is_never_held():
    rt = RealTimeStepping(1, DT, command_timeout=1.0)
    rt.on_tick(0.0)
    rt.on_published(0.0, stamp=100)
    rt.on_tick(DT)
    rt.on_published(DT, stamp=200)
    # the answer to the first state arrives after the second went out: 1.3 ms, and late
    assert rt.on_command(np.array([1.0]), 0.0013, stamp=100)
    assert rt.latency.max_s == pytest.approx(0.0013)  # unstamped, it would read 0.3 ms
    rt.on_tick(2 * DT)
    assert rt.late_commands == 1
    rt.on_published(2 * DT, stamp=300)
    assert rt.on_command(np.array([3.0]), 0.0021, stamp=300)
    assert not rt.on_command(np.array([2.0]), 0.0022, stamp=200)  # overtaken: dropped
    assert (rt.stale_commands, rt.last_drop) == (1, "stale")
    assert list(rt.on_tick(3 * DT).tau) == [3.0]
    assert (rt.late_commands, rt.commanded_steps) == (1, 2)
    assert rt.latency.count == 2
    rt.reset_command()  # after a reset any stamp is taken again
    assert rt.on_command(np.array([4.0]), 0.0031, stamp=200)


def test_a_lockstep_step_takes_only_the_answer_with_its_stamp():
    ls = LockstepStepping(resend_after=0.5)
    assert ls.try_start(1, True)
    ls.on_published(0.0, stamp=0)
    assert ls.on_command(stamp=0) is LockstepAction.ADVANCE
    ls.on_published(0.01, stamp=1_000_000)
    assert ls.on_command(stamp=0) is LockstepAction.IGNORE  # a repeated answer to step 0
    assert ls.stale_commands == 1
    assert ls.awaiting
    assert ls.on_command() is LockstepAction.ADVANCE  # unstamped: answers the step out
    ls.on_published(0.02, last=True, stamp=2_000_000)
    assert ls.on_command(stamp=2_000_000) is LockstepAction.FINISH


def test_steps_without_any_command_keep_the_unstamped_figure():
    """steps_without_command: no command at all between a state and the next tick (what
    late_commands meant before commands were stamped); an answer to an older state still
    counts as a command there, not as an answer."""
    rt = RealTimeStepping(1, DT, command_timeout=1.0)
    rt.on_tick(0.0)
    rt.on_published(0.0, stamp=100)
    rt.on_command(np.array([1.0]), 0.0004, stamp=100)
    rt.on_tick(DT)
    rt.on_published(DT, stamp=200)
    rt.on_command(np.array([1.0]), 0.0014, stamp=100)  # the old state's answer, again
    rt.on_tick(2 * DT)
    rt.on_published(2 * DT, stamp=300)
    rt.on_tick(3 * DT)  # nothing at all
    assert (rt.late_commands, rt.steps_without_command, rt.commanded_steps) == (2, 1, 3)


def test_lockstep_waits_settle_s_with_everything_matched_before_step_0():
    ls = LockstepStepping(resend_after=0.5, settle_s=2.0)
    assert not ls.try_start(1, True, now=10.0)  # matched from now on
    assert not ls.try_start(1, True, now=11.9)
    assert not ls.try_start(1, False, now=12.0)  # a subscriber lost: the wait starts over
    assert not ls.try_start(1, True, now=12.5)
    assert not ls.try_start(1, True, now=14.4)
    assert ls.try_start(1, True, now=14.5)
    assert ls.started


def stamp(k: int) -> int:
    """The stamp [ns] of step k's state in the tests below (a wall clock from 1 ms)."""
    return (k + 1) * 1_000_000


def test_a_stamped_command_is_as_old_as_the_state_it_answers():
    """The watchdog times a stamped command from its state: a controller that falls
    silent is zeroed command_timeout after the state it last answered went out (the
    simulator on time), and answers held up in a queue (a stalled controller, a killed
    controller's last samples delivered late) are refused when their state is older than
    command_timeout, whenever they arrive."""
    rt = RealTimeStepping(1, DT, command_timeout=0.0505)
    rt.on_tick(0.0)
    rt.on_published(0.0, stamp=stamp(0))
    assert rt.on_command(np.array([1.0]), 0.0004, stamp=stamp(0))
    taus, events = [], []
    for k in range(1, 60):  # the controller answers nothing more
        tick = rt.on_tick(k * DT)
        taus.append(tick.tau[0])
        events.append(tick.event)
        rt.on_published(k * DT, stamp=stamp(k))
    # the held answer to state 0 is applied on steps 1-50 (50 ms), zeroed from step 51
    assert taus == [1.0] * 50 + [0.0] * 9
    assert events.index(WatchdogEvent.TRIPPED) == 50
    assert rt.watchdog_trips == 1
    # the controller's queue flushes: its answer to state 5 is 54 steps behind the newest
    # (54.5 ms old in the arm's time)
    assert not rt.on_command(np.array([2.0]), 59.5 * DT, stamp=stamp(5))
    assert (rt.expired_commands, rt.last_drop) == (1, "expired")
    assert rt.on_command(np.array([3.0]), 59.6 * DT, stamp=stamp(59))  # the newest: taken
    back = rt.on_tick(60 * DT)
    assert (back.tau[0], back.event) == (3.0, WatchdogEvent.RECOVERED)
    rt.on_published(60 * DT, stamp=stamp(60))
    # an answer to a state no longer among the recent ones is placed by the stamps' difference
    for k in range(61, 200):
        rt.on_tick(k * DT)
        rt.on_published(k * DT, stamp=stamp(k))
    assert not rt.on_command(np.array([4.0]), 199.5 * DT, stamp=stamp(100))  # 99 steps behind
    assert rt.expired_commands == 2


def test_the_simulators_own_stall_does_not_trip_the_watchdog():
    """When the simulator's process stalls (descheduled on a busy machine), the arm stands
    still with it: a controller that answered its newest state is not late, whether that
    answer came before the stall or out of the queue after it. Before, every stall longer
    than command_timeout tripped the watchdog of a controller that had answered every
    state (a CI run's simulator stalled 56 ms at 200 Hz: one trip, zero torque)."""
    rt = RealTimeStepping(1, DT, command_timeout=0.0505)
    rt.on_tick(0.0)
    rt.on_published(0.0, stamp=stamp(0))
    assert rt.on_command(np.array([1.0]), 0.0003, stamp=stamp(0))
    assert rt.on_tick(DT).tau[0] == 1.0
    rt.on_published(DT, stamp=stamp(1))
    assert rt.on_command(np.array([2.0]), DT + 0.0003, stamp=stamp(1))
    woke = DT + 0.060  # the simulator's next tick comes 60 ms late
    tick = rt.on_tick(woke)
    assert (tick.tau[0], tick.event, rt.missed_periods) == (2.0, None, 59)
    rt.on_published(woke, stamp=stamp(61))
    # a stall before the answer to the newest state came: the answer waits in the queue,
    # the tick runs first and holds the answer to the state before (two steps of the arm)
    later = woke + 0.080
    tick = rt.on_tick(later)
    assert (tick.tau[0], tick.event) == (2.0, None)
    rt.on_published(later, stamp=stamp(141))
    assert rt.on_command(np.array([3.0]), later + 0.0001, stamp=stamp(61))  # not expired
    assert rt.expired_commands == 0
    # a controller that stops answering is still zeroed after command_timeout of the arm's
    # time, stalls or not: 50 more steps, each tick 3 ms late
    t, taus = later, []
    for k in range(142, 200):
        t += 3 * DT
        taus.append(rt.on_tick(t).tau[0])
        rt.on_published(t, stamp=stamp(k))
    # the answer to the state of stamp 61 steps the arm to 141, then 48 more: 50 steps of
    # 1 ms; the 51st is zeroed
    assert taus.index(0.0) == 49
    assert rt.watchdog_trips == 1


def test_a_command_answering_no_state_published_is_refused_and_locks_nothing():
    """A command stamped after the newest state (2**31 - 1 s: a spoof, a clock gone wrong)
    answers nothing the simulator published: refused, counted, and the held stamp is not
    moved, so the next valid answer is taken (before, one such command made every later
    valid one 'stale' for the rest of the run)."""
    rt = RealTimeStepping(1, DT, command_timeout=0.05)
    rt.on_tick(0.0)
    rt.on_published(0.0, stamp=1_000_000)
    assert not rt.on_command(np.array([9.0]), 0.0002, stamp=(2**31 - 1) * 10**9)
    assert (rt.future_commands, rt.last_drop) == (1, "future")
    assert rt.on_command(np.array([1.0]), 0.0003, stamp=1_000_000)
    assert list(rt.on_tick(DT).tau) == [1.0]
    assert rt.stale_commands == 0


def test_real_time_stamps_advance_by_the_simulated_time_and_restart_at_the_wall_clock():
    """A stamp is the arm's time: the wall clock at step 0 plus k·dt. A tick 58 ms late
    (one step taken) is one period later in the stamps, so an estimator that predicts
    across the stamps' gap predicts one period, not 59 (before, a CI run's filter diverged
    so). After a reset the stamps start at the wall clock again, later than any before."""
    stamps = RealTimeStamps()
    assert stamps.stamp(wall_ns=5_000_000_000, sim_ns=0) == 5_000_000_000
    assert stamps.stamp(5_001_000_137, 1_000_000) == 5_001_000_000  # timer jitter: not in it
    late = stamps.stamp(5_060_000_000, 2_000_000)  # the simulator's process stalled
    assert late == 5_002_000_000
    stream = MeasurementStream(dt_ns=1_000_000, max_bridged=100)
    stream.stepped(5_001_000_000)
    assert stream.classify(late).periods == 1
    stamps.restart()
    again = stamps.stamp(6_000_000_000, 0)
    assert again == 6_000_000_000 > late
    assert stamps.stamp(6_001_000_500, 1_000_000) == 6_001_000_000
