"""The real-time host: the suite in one process, one loop per period, the ros2_control way.

ros2_control's controller_manager runs one thread per period: ``read()`` from the
hardware, ``update()`` on every active controller, ``write()`` to the hardware; topics
are for everyone else. The host does the same with the suite's own nodes, built in one
process (:class:`Host`):

1. the simulator steps: the measurement of step k (its deadline timer, in real time);
2. the estimator updates on it;
3. the active controller updates on the estimate (or on the truth, or the joints);
4. its command goes to the simulator's command gate, the claim judged as ever, and is
   held for the next step (real time) or advances the arm (lockstep);
5. then the tick's messages are published, on the same topics, with the same content and
   QoS as ever: the recorder, rviz, Foxglove and outside nodes see what they always saw.

The nodes are the ones ``ros2 run`` starts, with their parameters, lifecycle, services,
``/diagnostics``, the hand-over and the command claim; between them the messages go by a
call (:class:`~flexlink_msgs_py.runtime.hosting.Hosting`), not over DDS. Everything
from outside (parameters, ``switch_controller.py``, an outside controller's commands,
``~/reset``) is handled by the same executor between ticks. On sim time (lockstep) the
hosted estimator and controllers follow the simulator's ``/clock`` by the same call.

The recorder is an observer in a process of its own in real time, off the loop's core.
In lockstep, where only throughput counts, it is a hosted node too: the bag is written
from the same bytes by a call, and its DDS subscriptions record the nodes outside the
host (the processes of a study are then one per run, not two).

The loop thread asks for SCHED_FIFO in real time (:func:`request_fifo`) and goes on
without it, saying so in one line, when the OS refuses. The host's own node (``host``)
puts its tick-work percentiles, overruns and where the time goes
(:class:`~flexlink_control.suite.tick_stats.TickStats`) on ``/diagnostics`` every second.

A law that never returns blocks the loop, and so the arm's simulated steps and every
topic: on a real arm the drive's own watchdog must then stop it, as with ros2_control
(docs/realtime.md).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ROSClock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from flexlink_control.suite.tick_stats import TickStats
from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.codec.command_topics import COMMAND_TOPICS
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.runtime import fastdds
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.runner import NodeLaunch, Spinner, freeze_heap

__all__ = ["DEFAULT_FIFO_PRIORITY", "PROFILE_ENV", "Host", "HostError", "host_launches", "request_fifo"]

#: Fast DDS's variable for an XML profiles file: the host sets its own (it ignores its
#: own endpoints: :func:`flexlink_msgs_py.runtime.fastdds.profile`)
PROFILE_ENV = fastdds.PROFILE_ENV

#: what the loop thread asks for in real time (ros2_control_node asks for 50)
DEFAULT_FIFO_PRIORITY = 50
#: lockstep: the executor gets a turn (parameters, services, outside messages) this often
#: [s], for this long (it handles one event a call: 800 commands of an intruder took 16 s
#: to be read at one call every 20 ms)
_SPIN_EVERY_S = 0.02
_SPIN_FOR_S = 0.001


class HostError(ConfigurationError):
    """A hosted node refused its configuration (the message names the node)."""


def request_fifo(priority: int) -> str | None:
    """Ask SCHED_FIFO at ``priority`` for the calling thread; None if granted, else the one
    line that says it was refused and the loop goes on without it."""
    if priority <= 0:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return (
            f"host: SCHED_FIFO {priority} refused ({exc.strerror or exc}); the loop runs under the "
            "default policy (grant CAP_SYS_NICE or an rtprio limit: docs/realtime.md)"
        )
    return None


class Host:
    """The suite's nodes, built in this process around one :class:`Hosting`, and their loop.

    Args:
        launches: the nodes, in start order (the simulator among them, and in lockstep
            the recorder: :func:`host_launches`).
        lockstep: the suite's timing mode.
        fifo_priority: SCHED_FIFO priority of the loop thread in real time (0: none).
        max_speed: lockstep: at most this many simulated seconds per wall second (0: as
            fast as the loop goes), as a simulator's real-time factor: a run to watch in
            rviz at 1, or one that a tool must reach mid-run.
        start_subscribers: subscribers outside the host, per topic (relative names, as a
            :class:`~flexlink_msgs_py.topology.Topology` gives them: the recorder's); step 0
            waits until every hosted publisher of such a topic has matched that many, so the
            bag holds the whole run.
    """

    def __init__(
        self,
        launches: Sequence[NodeLaunch],
        lockstep: bool,
        fifo_priority: int = DEFAULT_FIFO_PRIORITY,
        max_speed: float = 0.0,
        start_subscribers: Mapping[str, int] | None = None,
    ) -> None:
        if not (max_speed >= 0.0 and math.isfinite(max_speed)):
            raise ValueError(f"max_speed must be finite and >= 0, got {max_speed}")
        self.launches = list(launches)
        self.lockstep = lockstep
        self.max_speed = max_speed if lockstep else 0.0
        self.fifo_priority = 0 if lockstep else fifo_priority
        self.hosting = Hosting()
        self.nodes: dict[str, Node] = {}
        self.sim: Any = None
        self.stats: TickStats | None = None
        self.roles: dict[str, str] = {}
        self.fifo_refused: str | None = None
        self.node: Node | None = None  # the host's own: its status on /diagnostics
        self.start_subscribers = dict(start_subscribers or {})

    # -- building -------------------------------------------------------------------
    def build(self, spinner: Spinner) -> None:
        """Create every node (consumers first) on ``spinner`` and wire the loop."""
        for launch in self.launches:
            factory = getattr(importlib.import_module(launch.module), launch.cls)
            overrides = [Parameter(k, value=v) for k, v in launch.parameters.items()]
            remaps = [arg for rule in launch.remaps for arg in ("-r", rule)]
            cli = ["--ros-args", *remaps] if remaps else None
            try:
                node = factory(launch.name, parameter_overrides=overrides, cli_args=cli, hosting=self.hosting)
            except ConfigurationError as exc:  # as a node of its own: one line naming it
                raise HostError(f"{launch.name}: {exc}") from None
            self.nodes[launch.name] = node
            spinner.add_node(node)
        self.sim = self.nodes["simulator"]
        for name, node in self.nodes.items():  # whose handlers' time goes to which stage
            role = {"estimator": "filter", "recorder": "record"}.get(name, "law")
            role = "command" if node is self.sim else role
            self.roles[node.get_fully_qualified_name()] = role
        self.barriers = frozenset(self.sim.resolve_topic_name(t) for t in COMMAND_TOPICS)
        if self.lockstep:  # the hosted nodes follow the simulator's /clock by a call
            self.clocks: list[ROSClock] = []
            for node in self.nodes.values():
                clock = node.get_clock()
                if node is not self.sim and isinstance(clock, ROSClock):
                    clock._set_ros_time_is_active(True)
                    self.clocks.append(clock)
            self.hosting.subscribe(self.sim.resolve_topic_name(topics.CLOCK), "/host", self.on_clock)
        self.stats = TickStats(0.0 if self.lockstep else self.sim.config.dt)
        if not self.lockstep:  # the simulator's deadline timer drives the loop
            (self.timer,) = self.sim.deadline_timers
            self.sim_tick = self.timer.callback
            self.timer.callback = self.on_tick
        shared = self.launches[0].remaps if self.launches else ()  # the namespace's
        rules = [a for rule in shared for a in ("-r", rule)]
        self.node = Node("host", cli_args=["--ros-args", *rules] if rules else None)
        self.diag_pub = self.node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.STATUS_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.node.create_timer(1.0, self.on_status_timer, clock=steady)
        spinner.add_node(self.node)
        if self.start_subscribers:
            self.sim.start_conditions.append(self.outside_subscribers_matched)

    def outside_subscribers_matched(self) -> bool:
        """Every hosted publisher of a topic in ``start_subscribers`` has matched its count."""
        nodes = [*self.nodes.values(), *([self.node] if self.node is not None else [])]
        for node in nodes:
            wanted = {node.resolve_topic_name(t): c for t, c in self.start_subscribers.items()}
            for pub in node.publishers:
                if pub.get_subscription_count() < wanted.get(pub.topic_name, 0):
                    return False
        return True

    def on_clock(self, data: bytes, _sender: str) -> None:
        now = Time(nanoseconds=cdr.leading_stamp_ns(data), clock_type=ClockType.ROS_TIME)
        for clock in self.clocks:
            clock.set_ros_time_override(now)

    # -- the loop -----------------------------------------------------------------------
    def on_tick(self) -> None:
        """One real-time period: the simulator's tick, then everything it sets off, then
        the tick's messages out."""
        assert self.stats is not None
        start = time.monotonic()
        self.sim_tick()
        sim_s = time.monotonic() - start
        self.hosting.drain()
        end = time.monotonic()
        self.stats.add(start, end, self._stages(sim_s), self.timer.due_s)

    def _stages(self, sim_s: float) -> dict[str, float]:
        stages = {"simulator": sim_s}
        for owner, seconds in self.hosting.take_stages().items():
            role = self.roles.get(owner, owner)
            stages[role] = stages.get(role, 0.0) + seconds
        return stages

    def step_lockstep(self) -> None:
        """One lockstep step: deliver until the command has advanced the arm."""
        assert self.stats is not None
        start = time.monotonic()
        self.hosting.drain(self.barriers)
        end = time.monotonic()
        stages = self._stages(0.0)
        # the simulator's step runs inside its command handler: the arithmetic is its
        stages["simulator"], stages["command"] = stages.get("command", 0.0), 0.0
        self.stats.add(start, end, stages)

    def run(self, should_stop: Callable[[], bool] = lambda: False, drain_s: float = 0.5) -> int:
        """Build, loop until the simulator is done (0), ``should_stop()`` (1) or a signal
        (128 + it); then let in-flight messages out and destroy the nodes.

        Raises:
            HostError: a node refused its configuration; nothing ran."""

        def done() -> bool:
            return bool(self.sim.done)

        # read when the first node creates the participant (and kept by Fast DDS for the
        # rest of the process: fastdds.host_profile_in_force)
        profile = fastdds.use_host_profile(Path(tempfile.mkdtemp(prefix="flexlink_host_")))
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        stop = {"signal": 0}
        previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
        for sig, handler in previous.items():
            if handler is not signal.SIG_IGN:
                signal.signal(sig, lambda signum, _f: stop.update(signal=signum))
        spinner = Spinner()
        try:
            self.build(spinner)
            freeze_heap()
            self.hosting.start_thread()  # before SCHED_FIFO: it stays under the default policy
            self.fifo_refused = request_fifo(self.fifo_priority)
            if self.fifo_refused:
                print(self.fifo_refused, file=sys.stderr, flush=True)
            hosting = self.hosting
            last_spin = time.monotonic()
            paced_from: tuple[float, float] | None = None  # (wall, sim time) of the first step
            while not done() and not stop["signal"]:
                if should_stop():
                    return 1
                if self.lockstep and hosting.pending:
                    self.step_lockstep()
                    now = time.monotonic()
                    if self.max_speed:  # not ahead of max_speed × the wall time since the start
                        paced_from = paced_from or (now, self.sim.sim.time)
                        due = paced_from[0] + (self.sim.sim.time - paced_from[1]) / self.max_speed
                        if due > now:
                            spinner.spin_once(due - now)  # the executor's turn while it waits
                            now = last_spin = time.monotonic()
                            continue
                    if now - last_spin < _SPIN_EVERY_S:
                        continue
                    last_spin = now
                    while time.monotonic() - now < _SPIN_FOR_S:  # one event a call: several
                        spinner.spin_once(0.0)
                else:
                    spinner.spin_once(0.05)
                if hosting.pending and not self.lockstep:
                    hosting.drain()  # what a callback published between ticks (diagnostics)
            until = time.monotonic() + drain_s
            while time.monotonic() < until and not stop["signal"]:
                spinner.spin_once(0.05)
                hosting.drain()
            return 0 if done() or not stop["signal"] else 128 + stop["signal"]
        finally:
            request_fifo(0)
            self._close(spinner)
            os.environ.pop(PROFILE_ENV, None)
            shutil.rmtree(profile.parent, ignore_errors=True)
            for sig, handler in previous.items():  # a caller's own (a host run in a test process)
                if handler is not None:  # None: set outside Python, cannot be put back from here
                    signal.signal(sig, handler)

    def _close(self, spinner: Spinner) -> None:
        if self.sim is not None:
            # before the last delivery: in lockstep each delivered answer steps the arm and
            # publishes the next step, so a drain after a Ctrl-C ran the rest of the run
            # (the remaining 115 s of a 120 s run, 48 s of wall time) before the host ended
            self.sim.stop()
            self.hosting.drain()
            self.publish_status()
            self.hosting.drain()
            self.hosting.stop_thread()
            self.flush()
        recorder = self.nodes.get("recorder")
        if recorder is not None:
            recorder.close()  # type: ignore[attr-defined]  # the bag, after the last message
        spinner.shutdown()
        for node in self.nodes.values():
            node.destroy_node()
        if self.node is not None:
            self.node.destroy_node()
        rclpy.try_shutdown()

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait until reliable subscribers have acknowledged what every hosted node
        published (a recorder of the last steps), at most ``timeout_s`` in all
        (:func:`~flexlink_msgs_py.runtime.fastdds.wait_for_acks`)."""
        nodes = [*self.nodes.values(), *([self.node] if self.node is not None else [])]
        fastdds.wait_for_acks([pub for node in nodes for pub in node.publishers], timeout_s)

    # -- status -------------------------------------------------------------------------
    def status_values(self) -> dict[str, Any]:
        assert self.stats is not None
        values: dict[str, Any] = {"form": "host", "mode": "lockstep" if self.lockstep else "realtime"}
        values.update(self.stats.summary())
        values["sched_fifo"] = "refused" if self.fifo_refused else (self.fifo_priority or "off")
        values["publish_failures"] = self.hosting.publish_failures
        return values

    def on_status_timer(self) -> None:
        self.publish_status()

    def publish_status(self) -> None:
        if self.stats is None or self.node is None:
            return
        ticks, overruns = self.stats.take_window()
        level = convert.OK
        text = f"{ticks} ticks in the last second"
        if overruns:
            level = convert.WARN
            text += f", {overruns} overran their period"
        status = convert.diagnostic_status(
            self.node.get_fully_qualified_name(), level, text, self.status_values()
        )
        msg = convert.diagnostic_array(self.node.get_clock().now().nanoseconds, [status])
        self.hosting.publish(
            self.diag_pub, msg, self.node.get_fully_qualified_name()
        )  # a hosted recorder's too

    def write_summary(self, path: Path) -> None:
        """The host's figures as JSON (launch.py's ``host_summary``)."""
        path.write_text(json.dumps(self.status_values(), indent=1), encoding="utf-8")


def host_launches(
    params: Mapping[str, Mapping[str, Any]], remaps: tuple[str, ...], record: bool = False
) -> list[NodeLaunch]:
    """The :class:`NodeLaunch` of each hosted node of a suite: all but the recorder, and
    the recorder too if ``record`` (lockstep: :func:`~flexlink_control.suite.wiring.hosts_recorder`)."""
    from flexlink_control.suite.registry import NODES

    return [
        NodeLaunch(name, NODES[name].module, NODES[name].cls, p, remaps)
        for name, p in params.items()
        if name != "recorder" or record
    ]
