"""The simulator's progress as JSON lines (pure: no ROS import).

With ``progress_json: true`` (``scripts/launch.py`` sets it) the simulator prints one line
a second while it runs (``"progress"``) and one when the run is complete (``"done"``) to
its standard output, each a JSON object whose ``flexlink_progress`` key names the event.
Scripts read these instead of the human log lines, whose wording is free to change.

Keys of both: ``node``, ``wall_time`` (Unix time [s]), ``sim_time_s``, ``real_time_factor``,
``mode``, and the simulator's counters (``steps``, ``missed_periods``, ``late_commands``,
``commanded_steps``, ``watchdog_trips``, ``rejected_commands``, ``lockstep_resends`` …)
with ``command_latency_count``, ``command_latency_p50_us``, ``_p99_us`` and ``_max_us``
(None before the first command). A real-time ``progress`` line also has ``window``: the late
steps and latency p99 [µs] since the line before (a trend).

The real-time host (``launch.py --form host``) prints one ``"host"`` line at the end:
its ticks, overruns, tick-work percentiles and each stage's mean, in µs
(:meth:`flexlink_control.suite.tick_stats.TickStats.summary`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

__all__ = ["DONE", "HOST", "KEY", "PROGRESS", "format_line", "parse_lines"]

KEY = "flexlink_progress"
PROGRESS = "progress"
DONE = "done"
HOST = "host"


def format_line(event: str, values: Mapping[str, Any]) -> str:
    """One line (no newline) for ``event``."""
    return json.dumps({KEY: event, **values}, ensure_ascii=False, separators=(",", ":"))


def parse_lines(text: str, event: str | None = None) -> list[dict[str, Any]]:
    """Every progress record in ``text`` (other output around them is skipped), in order;
    only those of ``event`` when given."""
    marker = '{"' + KEY + '"'
    records = []
    for line in text.splitlines():
        start = line.find(marker)
        if start < 0:
            continue
        try:
            record = json.loads(line[start:])
        except json.JSONDecodeError:
            continue  # a line cut by a killed process
        if isinstance(record, dict) and (event is None or record.get(KEY) == event):
            records.append(record)
    return records
