"""When the simulator steps, in each timing mode (docs/interface.md, Timing): pure protocol classes.

Times are float seconds of a monotonic clock, passed in by the caller, so every rule here
is tested without ROS or a wall clock (``tests/flexlink_sim/simulation/test_stepping.py``).

* :class:`RealTimeStepping`: a wall-clock tick at ``dt`` with the newest valid command
  held (zero-order hold). A command older than ``command_timeout`` trips the watchdog:
  zero torque until commands return. A stamped command (``joint_command``: its stamp is
  the state it answers) is as old as that state, an unstamped one as the newest state
  at its arrival. The age is the arm's, counted in the simulator's own steps: ``dt``
  for each state published since, plus the wall time since the newest went out, at
  most ``dt``. A controller that stops answering is zeroed ``command_timeout`` after the
  state it last answered went out, as on a wall clock when the ticks are on time; but
  when the simulator itself stalls (descheduled on a busy machine, its ticks late), the
  arm stands still with it, and a command that answers its newest state is as fresh as
  any command can be: before, a 56 ms stall of the simulator's process tripped the
  watchdog of a controller that had answered every state. A command that answers a
  state older than ``command_timeout`` (``expired_commands``), older than the held
  command's (``stale_commands``), or no state published yet (``future_commands``) is
  dropped, never applied. It also keeps
  the timing figures: periods the tick missed, steps whose answer came late (no answer
  to the step's state between its publication and the next tick),
  and the command latency: a stamped command's arrival minus the publication of the
  state it answers (exact); an unstamped one's (``effort_controller/commands``) minus the
  publication of the newest state (a lower bound).
* :class:`LockstepStepping`: step 0 waits until every command publisher of the suite is
  matched, then step k waits for the command that answers it: a stamped command answers
  step k only if its stamp is step k's (an answer to an earlier step, e.g. repeated after a
  re-send, is ``stale_commands`` and ignored); an unstamped one answers whatever step is
  out. A step left unanswered for ``resend_after`` seconds is sent again (the same
  messages), since a sample can be lost to a subscriber while discovery settles, and the
  controllers answer the repeated stamp again.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.simulation.latency import LatencyHistogram

__all__ = [
    "LockstepAction",
    "LockstepStepping",
    "RealTimeStamps",
    "RealTimeStepping",
    "Tick",
    "WatchdogEvent",
]

FloatArray = NDArray[np.float64]


class WatchdogEvent(Enum):
    TRIPPED = "tripped"
    RECOVERED = "recovered"


@dataclass(frozen=True)
class Tick:
    """What one real-time tick asks for.

    Attributes:
        tau: the torque to step with [N·m], ``(n,)``; None on the first tick, which only
            publishes the initial state.
        event: the watchdog's transition at this tick, if any.
    """

    tau: FloatArray | None
    event: WatchdogEvent | None = None


class RealTimeStamps:
    """The stamps of real-time states: the wall clock at the first step (and at the first
    after a reset) plus the simulated time since, so they advance by ``dt`` a step.

    A stamp is the arm's time. When the simulator falls behind (a period missed, its
    process descheduled), it still takes one step a tick: the stamps then lag the wall
    clock by what it lost, instead of saying that ``k`` periods passed where the arm moved
    one. Before, the estimator predicted across such a wall-clock gap as many periods as
    the gap held: a CI run at 500 Hz with 6 % of its periods missed diverged at
    t = 24.2 s (modal coordinate 1e3) under sliding mode on the estimate; the same loop on
    the pure core diverges at 26.5 s with 6 % double predictions and holds without them.
    A stamp never goes backwards: the stamps lag the wall clock, so a restart at the wall
    clock is later than any stamp before it."""

    def __init__(self) -> None:
        self._origin_ns: int | None = None

    def stamp(self, wall_ns: int, sim_ns: int) -> int:
        """The stamp [ns] of the state at simulated time ``sim_ns``, published at the wall
        time ``wall_ns``."""
        if self._origin_ns is None:
            self._origin_ns = wall_ns - sim_ns
        return self._origin_ns + sim_ns

    def restart(self) -> None:
        """The simulated time restarted (a reset): the next stamp is the wall clock again."""
        self._origin_ns = None


class RealTimeStepping:
    """The zero-order hold, the watchdog and the timing figures of real-time stepping."""

    def __init__(self, n_joints: int, dt: float, command_timeout: float):
        self.dt = dt
        self.command_timeout = command_timeout
        self.command = np.zeros(n_joints)
        self.last_command_s: float | None = None
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self.missed_periods = 0
        self.late_commands = 0
        self.steps_without_command = 0  # no command at all since the state went out
        self.commanded_steps = 0
        self.stale_commands = 0
        self.future_commands = 0  # answering no state published yet: refused
        self.expired_commands = 0  # answering a state older than command_timeout: refused
        self.last_drop = ""  # why on_command last returned False
        self.latency = LatencyHistogram()
        self.window_latency = LatencyHistogram()  # since the last take_window()
        self._window_late = 0
        self._published_s: float | None = None
        self._published_stamp: int | None = None
        self._published = 0  # states published so far: the index of the next one
        #: (stamp, sent, index) of the newest states
        self._recent: deque[tuple[int, float, int]] = deque(maxlen=_RECENT_STATES)
        self._held_stamp = -1
        self._held_index: int | None = None  # the state the held command answers
        self._command_since_publish = False
        self._any_since_publish = False
        self._last_tick: float | None = None
        self._zero = np.zeros(n_joints)

    @property
    def newest_stamp(self) -> int | None:
        """The stamp [ns] of the newest state published (None: none yet)."""
        stamp = self._published_stamp
        return stamp if stamp is not None and stamp >= 0 else None

    @property
    def started(self) -> bool:
        """The first tick has come (it publishes the initial state)."""
        return self._last_tick is not None

    def on_command(self, tau: FloatArray, now: float, stamp: int | None = None) -> bool:
        """A valid command arrived at ``now``, answering the state of ``stamp`` [ns] (None:
        unstamped). Returns False, and holds nothing, for a stamped command that answers
        no state published yet (``future_commands``), a state older than the held
        command's (``stale_commands``), or a state that went out more than
        ``command_timeout`` ago (``expired_commands``); :attr:`last_drop` then says which
        (``future``, ``stale``, ``expired``).

        A stamped command is as old as the state it answers (:meth:`age`), not as its
        arrival, so answers held up in a queue (a stalled controller, a dead controller's
        last samples delivered late) are never applied as fresh."""
        if stamp is None:
            sent, index = self._published_s, self._published - 1 if self._published else None
        else:
            sent, index = self._state(stamp)
        newest = self.newest_stamp
        if stamp is not None and newest is not None:
            if stamp > newest:
                self.future_commands += 1
                self.last_drop = "future"
                return False
            if stamp < self._held_stamp:
                self.stale_commands += 1
                self.last_drop = "stale"
                return False
            if index is not None and self.age(index, now) > self.command_timeout:
                self.expired_commands += 1
                self.last_drop = "expired"
                return False
        elif stamp is not None and stamp < self._held_stamp:  # nothing published: lockstep
            self.stale_commands += 1
            self.last_drop = "stale"
            return False
        if stamp is not None:
            self._held_stamp = stamp
        self.command = tau
        self.last_command_s = now
        self._held_index = index
        if sent is not None:
            self.latency.add(now - sent)
            self.window_latency.add(now - sent)
        if self._published_s is not None and (stamp is None or stamp == self._published_stamp):
            self._command_since_publish = True
        self._any_since_publish = True
        return True

    def age(self, index: int, now: float) -> float:
        """How old [s] the arm's state of publication ``index`` (0: the first state
        published) is at ``now``, in the simulator's time: ``dt`` for each state published
        after it, plus the wall time since the newest went out, at most ``dt`` (a stall
        of the simulator's own is not the controller's delay)."""
        since = min(max(now - (self._published_s or now), 0.0), self.dt)
        return (self._published - 1 - index) * self.dt + since

    def _state(self, stamp: int) -> tuple[float | None, int | None]:
        """When the state of ``stamp`` went out and its index: exact for one of the
        recent states; for an older one, from the oldest recent state and the stamps'
        difference (real-time stamps advance by ``dt`` a step, :class:`RealTimeStamps`:
        the index is exact; its publication time is the wall clock's estimate, later
        when the simulator lagged); (None, None) if no state went out yet, or ``stamp``
        is newer than any that did."""
        for got, sent, index in reversed(self._recent):
            if got == stamp:
                return sent, index
        if self._recent and stamp < self._recent[0][0]:
            oldest_stamp, oldest_sent, oldest_index = self._recent[0]
            behind = 1e-9 * (oldest_stamp - stamp)
            return oldest_sent - behind, oldest_index - max(1, math.ceil(behind / self.dt - 1e-9))
        return None, None

    def on_published(self, now: float, stamp: int = -1) -> None:
        """A step's state, stamped ``stamp`` [ns], went out at ``now``."""
        self._published_s = now
        self._published_stamp = stamp
        self._recent.append((stamp, now, self._published))
        self._published += 1
        self._command_since_publish = False
        self._any_since_publish = False

    def on_tick(self, now: float) -> Tick:
        if self._last_tick is not None and now - self._last_tick > 1.5 * self.dt:
            self.missed_periods += int((now - self._last_tick) / self.dt - 0.5)
        first = self._last_tick is None
        self._last_tick = now
        if first:
            return Tick(None)
        if self.last_command_s is None:  # no controller yet: zero torque, not a watchdog trip
            return Tick(self._zero)
        self.commanded_steps += 1  # steps since the first command: what can be late
        if not self._command_since_publish:
            self.late_commands += 1
        if not self._any_since_publish:  # the figure before commands were stamped
            self.steps_without_command += 1
        held = self._held_index
        age = now - self.last_command_s if held is None else self.age(held, now)
        fresh = age <= self.command_timeout
        event = None
        if not fresh and not self.watchdog_tripped:
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            event = WatchdogEvent.TRIPPED
        elif fresh and self.watchdog_tripped:
            self.watchdog_tripped = False
            event = WatchdogEvent.RECOVERED
        return Tick(self.command if fresh else self._zero, event)

    def reset_command(self) -> None:
        self.command = np.zeros_like(self.command)
        self._held_stamp = -1

    def take_window(self) -> tuple[int, float | None]:
        """Late steps and the latency p99 [s] since the last call (a trend), then restart."""
        late = self.late_commands - self._window_late
        p99 = self.window_latency.percentile(99)
        self._window_late = self.late_commands
        self.window_latency = LatencyHistogram()
        return late, p99


class LockstepAction(Enum):
    IGNORE = "ignore"  # nobody waits for a command: counted as unexpected
    ADVANCE = "advance"  # the answer to step k: step the arm, publish step k + 1
    FINISH = "finish"  # the answer to the last step: the run is complete


#: the states whose publication times are kept for timing a stamped answer
_RECENT_STATES = 64


class LockstepStepping:
    """Step k waits for its answer; an unanswered step is re-sent after ``resend_after``
    seconds (0: never)."""

    def __init__(self, resend_after: float, commanders: int = 1, settle_s: float = 0.0):
        self.resend_after = resend_after
        self.commanders = commanders
        self.settle_s = settle_s
        self._ready_since: float | None = None
        self.started = False
        self.awaiting = False
        self.last_step = False  # the step now out is the run's last
        self.unexpected_commands = 0
        self.stale_commands = 0
        self.resends = 0
        self._sent_s = 0.0
        self._stamp = -1

    def try_start(self, commanders: int, subscribers_matched: bool, now: float = 0.0) -> bool:
        """True once, when ``self.commanders`` command publishers (every controller of the
        suite, active or on standby: our reader must know the active one's writer before
        its first answer, or it drops it) and every needed subscriber have been matched
        for ``settle_s`` seconds (at ``now``, monotonic): a writer matching its reader does
        not mean the reader has matched the writer, and a late reader of a volatile topic
        loses what was sent before it matched (a recorder across hosts lost the first 256
        estimates)."""
        if self.started:
            return False
        if commanders < max(1, self.commanders) or not subscribers_matched:
            self._ready_since = None
            return False
        if self._ready_since is None:
            self._ready_since = now
        if now - self._ready_since < self.settle_s:
            return False
        self.started = True
        return True

    def on_published(self, now: float, last: bool = False, stamp: int = -1) -> None:
        """Step ``stamp`` [ns] went out at ``now`` (``last``: the run's last step)."""
        self.awaiting = True
        self.last_step = last
        self._sent_s = now
        self._stamp = stamp

    def on_command(self, stamp: int | None = None) -> LockstepAction:
        """A command arrived, answering step ``stamp`` (None: unstamped, or unreadable: a
        rejected answer still answers, with the last valid command held)."""
        if stamp is not None and stamp != self._stamp:
            self.stale_commands += 1  # an answer to another step: never applied to this one
            return LockstepAction.IGNORE
        if not self.awaiting:
            self.unexpected_commands += 1
            return LockstepAction.IGNORE
        self.awaiting = False
        return LockstepAction.FINISH if self.last_step else LockstepAction.ADVANCE

    def resend_due(self, now: float) -> bool:
        """True when the step out has waited ``resend_after`` s since it was (re-)sent;
        the caller sends it again."""
        if not (self.started and self.awaiting and self.resend_after > 0):
            return False
        if now - self._sent_s < self.resend_after:
            return False
        self._sent_s = now
        self.resends += 1
        return True
