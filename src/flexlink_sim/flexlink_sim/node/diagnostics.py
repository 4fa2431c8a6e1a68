"""What the simulator node says about its run, and whether it keeps real time.

Every second: a ``/diagnostics`` status (ERROR diverged, WARN watchdog tripped or
overloaded, else OK), the progress line in the log, and a JSON progress line with
``progress_json``. In real time each second is also a window of the load
(:class:`~flexlink_msgs_py.runtime.overload.OverloadWatch`): its real-time factor and missed
periods against ``overload_min_real_time_factor`` and ``overload_max_missed_fraction``;
the WARN when a window is overloaded names the figures, and an OK says when it recovers.
At the end: the final line, the totals on ``/diagnostics``, a WARN line if the whole run
did not keep real time, and the totals as JSON in ``run_summary`` (for launch.py).

A step that leaves the small-deflection model (:mod:`flexlink_sim.model.validity`) is a WARN on
``/diagnostics`` and in the log with the step and the figures, and the return an OK; at
most one of them a second (the counts keep every step), and every second's status is a
WARN while the state is outside.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Protocol

from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.runtime import progress
from flexlink_msgs_py.runtime.hosting import Hosting
from flexlink_msgs_py.runtime.overload import LoadWindow, OverloadWatch
from flexlink_msgs_py.runtime.pinning import PinnedInputs
from flexlink_sim.model.validity import Excursion
from flexlink_sim.node.command_inputs import CommandGate
from flexlink_sim.node.outputs import SimPublisher
from flexlink_sim.simulation import run_summary as run_report
from flexlink_sim.simulation.simulator import Simulator
from flexlink_sim.simulation.stepping import LockstepStepping, RealTimeStepping

__all__ = ["SimStatus", "SimulatorView", "load_verdict"]


def load_verdict(values: dict[str, Any], watch: OverloadWatch) -> LoadWindow:
    """The whole run's load from its status values."""
    periods = int(values["steps"]) + int(values["missed_periods"])
    return watch.run_verdict(
        float(values["wall_s"]), float(values["real_time_factor"]), int(values["missed_periods"]), periods
    )


class SimulatorView(Protocol):
    """What the status reads of the simulator node
    (:class:`~flexlink_sim.node.simulator_node.SimulatorNode`)."""

    sim: Simulator
    realtime: RealTimeStepping
    lockstep_stepping: LockstepStepping
    gate: CommandGate
    pinned: PinnedInputs
    out: SimPublisher
    hosting: Hosting | None
    counts: dict[str, int]
    mode: str
    lockstep: bool
    done: bool
    last_stamp_ns: int | None

    @property
    def started(self) -> bool: ...

    def get_logger(self) -> Any: ...

    def get_clock(self) -> Any: ...

    def get_fully_qualified_name(self) -> str: ...


class SimStatus:
    def __init__(self, node: SimulatorView, values: dict[str, Any]) -> None:
        self.node = node
        self.progress_json: bool = values["progress_json"]
        self.summary = Path(values["run_summary"]) if values["run_summary"] else None
        self.load = OverloadWatch(
            values["overload_min_real_time_factor"], values["overload_max_missed_fraction"]
        )
        self.wall_start = time.monotonic()
        self.last_rejection = ""
        self.last_load: LoadWindow | None = None
        self._excursion_reported = -1.0  # wall time of the last excursion report
        self.last_excursion = ""

    def values(self) -> dict[str, Any]:
        n = self.node
        extra = {
            "last_rejection": self.last_rejection,
            "mode": n.mode,
            **n.gate.status(),
            **n.pinned.status(),
        }
        # the suite's clock: the stamp of the last state published (what --start-in counts on)
        extra["clock_s"] = None if n.last_stamp_ns is None else n.last_stamp_ns * 1e-9
        hosted = n.hosting.publish_failures if n.hosting is not None else 0  # the host's, all nodes
        extra["publish_failures"] = n.out.publish_failures + hosted
        if n.sim.validity is not None:
            extra.update(n.sim.validity.values())
            extra["validity_last_change"] = self.last_excursion
        if self.last_load is not None:
            extra["load_last_window"] = self.last_load.text()
            extra["overloaded_windows"] = self.load.overloaded_windows
        wall = time.monotonic() - self.wall_start
        return run_report.status_values(n.sim, n.realtime, n.lockstep_stepping, n.counts, wall, extra)

    def publish(self, level: bytes, message: str) -> None:
        n = self.node
        values = {k: "" if v is None else v for k, v in self.values().items()}
        n.out.diagnostics(n.get_fully_qualified_name(), level, message, values, n.get_clock())

    def on_excursion(self, excursion: Excursion) -> None:
        """The run left the validity range, or came back (at most one report a second)."""
        n = self.node
        assert n.sim.validity is not None
        self.last_excursion = excursion.text(n.sim.validity.bound)
        now = time.monotonic()
        if now - self._excursion_reported < 1.0:
            return
        self._excursion_reported = now
        if excursion.left:
            n.get_logger().warning(self.last_excursion)
        self.publish(convert.WARN if excursion.left else convert.OK, self.last_excursion)

    def on_timer(self) -> None:
        n = self.node
        running = n.started and not n.done
        change = None
        if running and not n.lockstep:
            rt = n.realtime
            judged = self.load.totals(
                time.monotonic(), n.sim.time, rt.missed_periods, n.counts["steps"] + rt.missed_periods
            )
            if judged is not None:
                self.last_load, change = judged
        if n.sim.diverged is not None:
            self.publish(convert.ERROR, f"integration stopped: {n.sim.diverged}")
        elif n.realtime.watchdog_tripped:
            self.publish(convert.WARN, "watchdog tripped: zero torque")
        elif self.load.overloaded and self.last_load is not None:
            self.publish(convert.WARN, f"not keeping real time: {self.last_load.text()}")
        elif change == "OK" and self.last_load is not None:
            self.publish(convert.OK, f"real time again: {self.last_load.text()}")
        elif n.sim.validity is not None and not n.sim.validity.inside:
            self.publish(convert.WARN, f"outside the small-deflection model: {self.last_excursion}")
        else:
            self.publish(convert.OK, "running" if n.started else "waiting for a controller")
        if change == "WARN" and self.last_load is not None:
            n.get_logger().warning(f"not keeping real time: {self.last_load.text()}")
        if running:
            values = self.values()
            if not n.lockstep:  # this period's late steps and command latency: a trend
                late, p99 = n.realtime.take_window()
                p99_us = None if p99 is None else round(p99 * 1e6)
                values["window"] = {"late_steps": late, "latency_p99_us": p99_us}
            n.get_logger().info(run_report.progress_text(values))
            self.print_progress(progress.PROGRESS, values)

    def finish(self) -> None:
        n = self.node
        values = self.values()
        n.get_logger().info(run_report.done_text(values, n.lockstep))
        if not n.lockstep:
            verdict = load_verdict(values, self.load)
            values["real_time_kept"] = not verdict.overloaded
            if verdict.overloaded:
                text = f"the run did not keep real time: {verdict.text()} (docs/performance.md)"
                n.get_logger().warning(text)
                self.publish(convert.WARN, text)
        self.print_progress(progress.DONE, values)
        self.publish(convert.OK, "done")  # the run's totals, for the bag
        if self.summary is not None:
            self.summary.write_text(json.dumps(values), encoding="utf-8")

    def print_progress(self, event: str, values: dict[str, Any]) -> None:
        if self.progress_json:
            record = {"node": self.node.get_fully_qualified_name(), "wall_time": time.time(), **values}
            print(progress.format_line(event, record), flush=True)
