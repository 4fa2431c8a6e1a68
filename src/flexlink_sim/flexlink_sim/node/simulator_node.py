"""The simulator node: the arm model behind the topics a real arm's sensors give.

Publishes joint_states, strain, sim/true_state, end_effector, contact_wrench, arm_marker,
/clock and /diagnostics; subscribes joint_command (stamped) and effort_controller/commands
(docs/interface.md; :func:`flexlink_sim.node.spec.topology`), both as raw bytes
(:mod:`flexlink_msgs_py.codec.command_topics`). Parameters: :mod:`flexlink_sim.node.spec`.

* ``mode: realtime``: the arm steps at ``rate_hz`` on absolute monotonic deadlines (a
  :class:`~flexlink_msgs_py.runtime.deadlines.DeadlineTimer` run by the spin loop, not a ROS
  timer) with the latest command held; the watchdog and the timing figures are
  :class:`~flexlink_sim.simulation.stepping.RealTimeStepping`. Header stamps are the node's clock
  (wall time); /clock carries the simulated time. The deadlines start once every topic in
  ``start_subscribers`` is matched and, with ``wait_for_recorder``, the recorder has said
  ``ready`` on recorder/status (its readers have matched too): a bag holds step 0.
* ``mode: lockstep``: step k's measurements are published (stamps = /clock = k·dt); the
  command answering them (a joint_command stamped k·dt, or any unstamped one) advances
  the arm (:class:`~flexlink_sim.simulation.stepping.LockstepStepping`). The run starts once the
  command publishers and every topic in ``start_subscribers`` are matched (and the
  recorder is ready, with ``wait_for_recorder``); a step
  unanswered for ``lockstep_resend_s`` is re-sent, the same messages.

Commands count only from the node that holds the command claim
(:mod:`flexlink_sim.node.command_inputs`): those of any other node are refused, counted per node
and reported. A rejected command (malformed, wrong length, non-finite) is never applied:
the last valid one stays held, the rejection counted and reported. In real time a second
that is not kept (:mod:`flexlink_sim.node.diagnostics`) is a WARN with its figures. A
diverging state stops the integration with an ERROR diagnostic; the node stays up and ``~/reset`` restores x0.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_srvs.srv import Trigger

from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.bag.recorder_spec import READY
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.codec.command_topics import COMMAND_TOPICS, CommandReader
from flexlink_msgs_py.parameters.on_node import NodeParameters
from flexlink_msgs_py.parameters.table import LOCKED_REASON
from flexlink_msgs_py.runtime.deadlines import DeadlineTimer
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_msgs_py.runtime.runner import run_node
from flexlink_msgs_py.runtime.sources import parse_sources
from flexlink_sim.node import spec
from flexlink_sim.node.command_inputs import CommandGate
from flexlink_sim.node.diagnostics import SimStatus
from flexlink_sim.node.outputs import SimPublisher
from flexlink_sim.node.robot_parameters import FIRST, declare_model
from flexlink_sim.simulation import run_summary
from flexlink_sim.simulation.simulator import Simulator
from flexlink_sim.simulation.stepping import (
    LockstepAction,
    LockstepStepping,
    RealTimeStamps,
    RealTimeStepping,
    WatchdogEvent,
)

__all__ = ["SimulatorNode", "main"]


class SimulatorNode(Node):
    """See the module docstring. Raises a ConfigurationError on a bad configuration."""

    def __init__(self, name: str = "simulator", hosting: Hosting | None = None, **kwargs: Any):
        super().__init__(name, **kwargs)
        self.hosting = hosting  # a node of the real-time host (flexlink_msgs_py.runtime.hosting)
        if hosting is not None:
            hosting.join(self.get_fully_qualified_name())
        self.model, self.mode, origin = declare_model(self, spec.PARAMETERS, True, ("rk4", "tip"))
        self.lockstep = self.mode == "lockstep"
        rest = spec.PARAMETERS.without(*FIRST)
        self.params = NodeParameters(self, rest, spec.sizes(self.model))  # every one read-only
        values = self.params.values
        spec.check_envelope(values, self.model)
        self.config = spec.sim_config(values, self.model)
        self.sim = Simulator(self.model, self.config)
        self.duration: float = values["duration"]
        self.required_subscribers = spec.start_requirements(values["start_subscribers"])
        self.realtime = RealTimeStepping(self.model.n_links, self.config.dt, values["command_timeout"])
        self.stamps = RealTimeStamps()  # real time: the wall clock at step 0 plus the simulated time
        commanders = values["lockstep_command_publishers"]
        self.lockstep_stepping = LockstepStepping(
            values["lockstep_resend_s"], commanders, values["lockstep_settle_s"]
        )
        self.out = SimPublisher(self, self.model, self.lockstep, values, hosting)
        #: the stamp [ns] of the last state published: the suite's clock
        self.last_stamp_ns: int | None = None
        self.commands = CommandReader(self.model.n_links)
        self.status = SimStatus(self, values)
        self.publish_diagnostics = self.status.publish
        warn = partial(self.publish_diagnostics, convert.WARN)  # a refused command's report
        sources = parse_sources(values["input_sources"], (topics.CONTROLLER_HANDOFF, topics.RECORDER_STATUS))
        self.pinned = PinnedInputs(self, sources, warn)
        self.gate = CommandGate(
            self, COMMAND_TOPICS, values["command_source"], self.on_command, warn, hosting, self.pinned
        )
        self.create_service(Trigger, "~/reset", self.on_reset)
        self.counts = {"steps": 0, "rejected_commands": 0}
        self._future_warned_s: float | None = None  # the last WARN of a command answering no state
        if self.sim.excursion is not None:  # x0 is outside the small-deflection model
            self.status.on_excursion(self.sim.excursion)
        self.done = False
        self._saturation_warned_s: float | None = None
        self.finishing: float | None = None  # wall time the last step was published
        self.create_timer(1.0, self.on_status_timer)
        if self.lockstep:
            self._start_timer = self.create_timer(0.01, self.on_lockstep_start)
            if self.lockstep_stepping.resend_after > 0:
                self.create_timer(min(0.1, self.lockstep_stepping.resend_after), self.on_resend_timer)
        #: what else step 0 waits for (a host adds its other publishers' subscribers)
        self.start_conditions: list[Callable[[], bool]] = []
        self.recorder_ready = not values["wait_for_recorder"]
        self.create_subscription(
            DiagnosticStatus,
            topics.RECORDER_STATUS,
            self.pinned.callback(topics.RECORDER_STATUS, self.on_recorder_status),
            qos.HANDOFF_QOS,
        )
        if not self.recorder_ready:
            self.start_conditions.append(lambda: self.recorder_ready)
        # run by the spin loop (flexlink_msgs_py.runtime.runner.Spinner), started by on_realtime_start
        self.deadline_timers = [] if self.lockstep else [DeadlineTimer(self.config.dt, self.on_realtime_tick)]
        if not self.lockstep:
            self._start_timer = self.create_timer(0.01, self.on_realtime_start)
        self.get_logger().info(run_summary.start_text(origin, self.mode, values))

    @property
    def started(self) -> bool:
        return self.lockstep_stepping.started if self.lockstep else self.realtime.started

    # -- commands -----------------------------------------------------------------
    def on_command(self, topic: str, data: bytes, who: str) -> None:
        """A command the claim lets through, from the node ``who``: applied, or dropped
        and counted for ``who`` with the reason."""
        tau, stamp = None, None  # stamp: the state it answers; None: unstamped, or unreadable
        try:
            tau, stamp = self.commands.read(topic, data)
        except convert.ConversionError as exc:
            self.counts["rejected_commands"] += 1
            self.gate.claim.drop(who, "rejected")
            self.status.last_rejection = f"{topic}: {exc}"
            self.publish_diagnostics(convert.WARN, f"rejected command on {topic}: {exc}")
        action = None
        if self.lockstep:
            ls = self.lockstep_stepping
            stale = ls.stale_commands
            action = ls.on_command(stamp)
            if action is LockstepAction.IGNORE:
                self.gate.claim.drop(who, "stale" if ls.stale_commands > stale else "unexpected")
        if tau is not None and action is not LockstepAction.IGNORE:  # lockstep: only the step's answer
            rt = self.realtime
            if not rt.on_command(tau, time.monotonic(), stamp):
                self.gate.claim.drop(who, rt.last_drop)
                if rt.last_drop == "future":
                    self.warn_future_command(topic, stamp)
        if action is LockstepAction.FINISH:
            self._finish()  # the answer to the last step: recorded, not applied
        elif action is LockstepAction.ADVANCE:
            self.advance(self.realtime.command)  # a rejected answer holds the last valid command

    def warn_saturation(self) -> None:
        """A WARN on /diagnostics when max_effort clipped a command: on the first, then at
        most once a second while it goes on (every step is counted, ``saturated_steps``).
        Before, a command of 1e308 N m was clipped to 100 N m without a word."""
        now = time.monotonic()
        if self._saturation_warned_s is not None and now - self._saturation_warned_s < 1.0:
            return
        self._saturation_warned_s = now
        assert self.sim.last_saturation is not None
        i, commanded, applied = self.sim.last_saturation
        self.publish_diagnostics(
            convert.WARN,
            f"saturated: joint{i + 1} commanded {commanded:.6g} N m, applied {applied:g} N m "
            f"(max_effort; {self.sim.saturated_steps} steps saturated so far)",
        )

    def warn_future_command(self, topic: str, stamp: int | None) -> None:
        """A WARN on /diagnostics for a command answering a state not published yet: on
        the first, then at most once a second while they go on (each is counted)."""
        now = time.monotonic()
        if self._future_warned_s is not None and now - self._future_warned_s < 1.0:
            return
        self._future_warned_s = now
        ahead = 1e-9 * ((stamp or 0) - (self.realtime.newest_stamp or 0))
        self.publish_diagnostics(
            convert.WARN,
            f"refused a command on {topic} stamped {ahead:.3g} s after the newest state: it answers "
            f"no state published ({self.realtime.future_commands} so far); later valid ones are taken",
        )

    # -- lockstep -----------------------------------------------------------------
    def on_lockstep_start(self) -> None:
        matched = self.out.subscribers_matched(self.required_subscribers)
        commanders = sum(sub.get_publisher_count() for sub in self.gate.subscriptions)
        if self.hosting is not None and self.gate.claim.holder in self.hosting.members:
            commanders += 1  # the active controller is a node of the same host: known
        if not self.gate.claim.ready:  # a hand-over suite: no active controller has said so yet
            return
        matched = matched and all(condition() for condition in self.start_conditions)
        if self.lockstep_stepping.try_start(commanders, matched, time.monotonic()):
            self._start_timer.cancel()
            self.get_logger().info("lockstep: controller matched, starting")
            self.publish_step()

    def on_resend_timer(self) -> None:
        if self.done or not self.lockstep_stepping.resend_due(time.monotonic()):
            return
        self.gate.check_holder()  # no answer: the holder may have left
        self.out.resend()
        self.publish_diagnostics(
            convert.WARN,
            f"lockstep: no answer to step {self.sim.step_index} for "
            f"{self.lockstep_stepping.resend_after:g} s, re-sent it",
        )

    def on_recorder_status(self, msg: DiagnosticStatus) -> None:
        """The recorder's readers have all matched (``wait_for_recorder``): step 0 may go."""
        if msg.level == convert.OK and msg.message == READY and not self.recorder_ready:
            self.recorder_ready = True
            self.get_logger().info(f"recorder {msg.name} is ready")

    # -- real time ----------------------------------------------------------------
    def on_realtime_start(self) -> None:
        """Start the deadlines once every subscriber of ``start_subscribers`` (the
        recorder's readers) and every start condition is matched: a bag then holds step 0."""
        (timer,) = self.deadline_timers
        if timer.next_s is not None or self.done:
            return
        if not self.out.subscribers_matched(self.required_subscribers):
            return
        if not all(condition() for condition in self.start_conditions):
            return
        self._start_timer.cancel()
        timer.start(time.monotonic())
        if self.required_subscribers or self.start_conditions:
            self.get_logger().info("real time: subscribers matched, starting")

    def on_realtime_tick(self) -> None:
        tick = self.realtime.on_tick(time.monotonic())
        if tick.event is WatchdogEvent.TRIPPED:
            timeout = self.realtime.command_timeout
            self.publish_diagnostics(
                convert.WARN, f"watchdog: no command for {timeout:g} s, applying zero torque"
            )
            self.gate.check_holder()  # the cause, if the holder has left
        elif tick.event is WatchdogEvent.RECOVERED:
            self.publish_diagnostics(convert.OK, "watchdog: commands are back")
        if tick.tau is None:
            self.publish_step()
        else:
            self.advance(tick.tau)

    # -- stepping and publishing --------------------------------------------------
    def advance(self, tau: np.ndarray) -> None:
        if self.done:
            return
        was_diverged = self.sim.diverged is not None
        saturated = self.sim.saturated_steps
        self.sim.step(tau)
        self.counts["steps"] += 1
        if self.sim.saturated_steps > saturated:
            self.warn_saturation()
        if self.sim.excursion is not None:
            self.status.on_excursion(self.sim.excursion)
        if self.sim.diverged is not None and not was_diverged:
            self.get_logger().error(
                f"integration stopped at t = {self.sim.diverged_at:.4f} s: {self.sim.diverged}"
            )
            self.publish_diagnostics(convert.ERROR, f"integration stopped: {self.sim.diverged}")
        last = bool(self.duration) and self.sim.time >= self.duration - 0.5 * self.config.dt
        if last:
            self.finishing = time.monotonic()
        self.publish_step(last)
        if last and not self.lockstep:
            self._finish()

    def publish_step(self, last: bool = False) -> None:
        wall = None
        if not self.lockstep:
            wall = self.stamps.stamp(self.get_clock().now().nanoseconds, round(self.sim.time * 1e9))
        stamp = self.out.publish(self.sim, wall)
        self.last_stamp_ns = stamp
        now = time.monotonic()
        if self.lockstep:
            self.lockstep_stepping.on_published(now, last, stamp)
        else:
            self.realtime.on_published(now, stamp)

    def _finish(self) -> None:
        self.done = True
        self.gate.finish()
        self.status.finish()

    def stop(self) -> None:
        """End the run here (a signal, a host that stops): no step after this one, the
        commands held by the gate judged, the totals final. Nothing if it is over."""
        if not self.done:
            self._finish()

    # -- status, reset, parameters --------------------------------------------------
    def status_values(self) -> dict[str, Any]:
        return self.status.values()

    @property
    def counters(self) -> dict[str, int]:
        """Every counter of the run by name (those of ``/diagnostics``)."""
        return {k: v for k, v in self.status_values().items() if k in run_summary.COUNTERS}

    def on_status_timer(self) -> None:
        if not self.done:
            self.gate.check_holder()
        if self.finishing is not None and not self.done and time.monotonic() - self.finishing > 2.0:
            self.get_logger().warning("no answer to the last step within 2 s")
            self._finish()
        self.status.on_timer()

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until reliable subscribers have acknowledged everything published."""
        self.out.flush(timeout_s)

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.params.locked:
            response.success, response.message = False, f"reset refused: {LOCKED_REASON}"
            self.publish_diagnostics(convert.WARN, response.message)
            return response
        self.sim.reset()
        self.stamps.restart()
        self.realtime.reset_command()
        response.success = True
        response.message = f"state reset to x0 at t = {self.sim.time:g} s"
        self.publish_diagnostics(convert.OK, response.message)
        return response


def main(args: list[str] | None = None) -> int:
    return run_node(
        SimulatorNode,
        "simulator",
        args=args,
        until=lambda node: node.done,
        before_destroy=lambda node: node.flush(),
        table=spec.PARAMETERS,
    )


if __name__ == "__main__":
    raise SystemExit(main())
