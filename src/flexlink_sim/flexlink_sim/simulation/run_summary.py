"""What the simulator says about its run: status values, the progress line and the final
line (pure: no ROS import). The same values go to ``/diagnostics``, to the JSON progress
lines (:mod:`flexlink_msgs_py.runtime.progress`) and, as text, to the log."""

from __future__ import annotations

from typing import Any

from flexlink_sim.simulation.simulator import Simulator
from flexlink_sim.simulation.stepping import LockstepStepping, RealTimeStepping

__all__ = ["COUNTERS", "done_text", "progress_text", "start_text", "status_values"]

COUNTERS = (
    "steps",
    "rejected_commands",
    "watchdog_trips",
    "missed_periods",
    "late_commands",
    "steps_without_command",
    "commanded_steps",
    "unexpected_commands",
    "stale_commands",
    "future_commands",  # real time: answering no state published yet (refused)
    "expired_commands",  # real time: answering a state older than command_timeout (refused)
    "lockstep_resends",
    # from nodes that do not hold the command claim (flexlink_sim.simulation.command_claim)
    "refused_commands",
    "superseded_commands",
    "claim_moves",
    "claim_departures",  # holders that left the graph holding the claim
    "publish_failures",  # messages the middleware refused, dropped (flexlink_sim.node.outputs)
    "validity_steps_outside",  # steps outside the small-deflection model (flexlink_sim.model.validity)
    "validity_excursions",
    "saturated_steps",  # steps whose command max_effort clipped
)


def status_values(
    sim: Simulator,
    realtime: RealTimeStepping,
    lockstep: LockstepStepping,
    counters: dict[str, int],
    wall_s: float,
    extra: dict[str, Any],
) -> dict[str, Any]:
    """The simulator's counters and timing figures, for every report of the run."""
    rt, ls = realtime, lockstep
    return {
        "steps": counters["steps"],
        "rejected_commands": counters["rejected_commands"],
        "watchdog_trips": rt.watchdog_trips,
        "missed_periods": rt.missed_periods,
        "late_commands": rt.late_commands,
        "steps_without_command": rt.steps_without_command,
        "commanded_steps": rt.commanded_steps,
        "unexpected_commands": ls.unexpected_commands,
        "stale_commands": rt.stale_commands + ls.stale_commands,
        "future_commands": rt.future_commands,
        "expired_commands": rt.expired_commands,
        "lockstep_resends": ls.resends,
        "saturated_steps": sim.saturated_steps,
        "sim_time_s": round(sim.time, 6),
        "wall_s": round(wall_s, 3),
        "real_time_factor": round(sim.time / wall_s, 3) if wall_s > 0 else 0.0,
        "watchdog_tripped": rt.watchdog_tripped,
        **{f"command_latency_{k}": v for k, v in rt.latency.summary_us().items()},
        "diverged": sim.diverged or "",
        "diverged_at_s": round(sim.diverged_at, 6) if sim.diverged_at is not None else "",
        **extra,
    }


def start_text(origin: str, mode: str, values: dict[str, Any]) -> str:
    """The start-up log line: the arm and where it came from
    (:func:`flexlink_sim.node.robot_parameters.declare_model`), the mode, the rate and the duration."""
    duration = f", {values['duration']:g} s" if values["duration"] else ""
    return f"{origin}; {mode} at {values['rate_hz']:g} Hz{duration}"


def progress_text(values: dict[str, Any]) -> str:
    """``t = 1.00 s (0.98× real time)``, with the last period's late steps and latency p99
    in real time (``values["window"]``)."""
    line = f"t = {values['sim_time_s']:.2f} s ({values['real_time_factor']:.2f}× real time)"
    window = values.get("window")
    if window is not None:
        p99 = window["latency_p99_us"]
        line += f", last period: {window['late_steps']} late steps, latency p99 "
        line += "—" if p99 is None else f"{p99:.0f} µs"
    return line


def done_text(values: dict[str, Any], lockstep: bool) -> str:
    """The run's final log line."""
    timing = ""
    if not lockstep:
        lat = {k: values[f"command_latency_{k}"] for k in ("p50_us", "p99_us", "max_us", "count")}
        latency = (
            f"command latency p50 {lat['p50_us']} µs p99 {lat['p99_us']} µs max {lat['max_us']} µs "
            f"({lat['count']} commands)"
            if lat["count"]
            else "no commands received"
        )
        dropped = "".join(
            f", {values[key]} {what}"
            for key, what in (
                ("expired_commands", "commands answering a state older than command_timeout"),
                ("future_commands", "commands answering no state published yet"),
            )
            if values.get(key)
        )
        timing = (
            f", late commands {values['late_commands']} of {values['commanded_steps']} steps "
            f"since the first, {latency}{dropped}"
        )
    elif values["lockstep_resends"]:
        timing = f", lockstep re-sends {values['lockstep_resends']}"
    return (
        f"done: {values['sim_time_s']:g} s simulated in {values['wall_s']:.2f} s wall "
        f"({values['real_time_factor']:.2f}× real time); steps {values['steps']}, "
        f"missed periods {values['missed_periods']}, watchdog trips {values['watchdog_trips']}, "
        f"rejected commands {values['rejected_commands']}{_refused(values)}{timing}"
    )


def _refused(values: dict[str, Any]) -> str:
    """``, refused commands 1750 (/intruder 1750)``: commands from nodes without the claim."""
    refused = values.get("refused_commands", 0)
    text = f", refused commands {refused} ({values['refused_by_node']})" if refused else ""
    if values.get("claim_departures"):
        text += f", claim holders that left the graph {values['claim_departures']}"
    return text
