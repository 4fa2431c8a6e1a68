#!/usr/bin/env python3
"""Long-run check of the node suite: memory, latency trend, and no lost messages.

    .venv/bin/python scripts/soak.py                       # 10 min real time + 2 min lockstep
    .venv/bin/python scripts/soak.py --minutes 4 --rate-hz 500 --form host   # every command kept?
    .venv/bin/python scripts/soak.py --minutes 0.6 --lockstep-seconds 3 --form processes  # CI

1. **Real time**: the §5.3.4.2 chain (simulator → estimator → sliding mode) at
   ``--rate-hz`` for ``--minutes``, in launch.py's ``--form`` (the host by default; the
   processes form gives a memory figure per node), recorded to a bag. Every 2 s the
   resident memory (RSS) of each process is read from /proc, and each second the
   simulator logs that second's late steps and command-latency p99.
   - Nothing lost: the bag must start at step 0 and hold every command the suite sent
     (:func:`recorded`: in the host one a step, without a gap).
   - Memory growth is RSS at the end minus RSS once the first fifth of the run, and at
     least 15 s, is over (imports, discovery and allocator warm-up done). It must stay under
     ``--max-growth-mb`` per process (default 20 MB).
   - The latency trend is the median of the per-second p99 over the last third of the run
     against the first third, reported. With ``--max-latency-rise`` it is also checked.
2. **Lockstep**: the same chain, in the real-time host (launch.py's default), recorded to a
   bag for ``--lockstep-seconds`` simulated. Every
   step must be in the bag: joint_states, state estimates and commands, 1 + steps each,
   with stamps k·dt and no gap.

Exit 0 when every check holds, 1 otherwise; ``--json`` writes every figure.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from flexlink_msgs_py import topics
from flexlink_msgs_py.bag.reader import header_stamps, read_run
from flexlink_msgs_py.runtime import proc_stats, progress
from flexlink_msgs_py.yaml_files import read_yaml

ROOT = Path()  # experiments/ is the working directory's (the repository's)

EXPERIMENT = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"
#: memory is compared from here on: a node process under load was still importing (its RSS
#: rising from 114 to 162 MB) 4 s after launch in CI
WARM_UP_S = 15.0


def chain(tmp: Path, rate_hz: float = 1000.0) -> Path:
    """The soak's experiment at ``rate_hz``, written into ``tmp``."""
    doc = read_yaml(EXPERIMENT)
    doc["experiment"].pop("standby", None)
    doc["experiment"]["rate_hz"] = rate_hz
    path = tmp / f"chain_{rate_hz:g}hz.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def real_time(
    experiment: Path,
    minutes: float,
    domain_id: int,
    log: Path,
    bag: Path,
    form: str = "host",
    rate_hz: float = 1000.0,
) -> dict[str, Any]:
    seconds = 60.0 * minutes
    cmd = [sys.executable, "-m", "flexlink_control.cli.launch", str(experiment), "--duration", f"{seconds:g}"]
    cmd += ["--domain-id", str(domain_id), "--progress-json", "--form", form, "--bag", str(bag)]
    rss: dict[str, list[tuple[float, float]]] = {}
    start = time.monotonic()
    with log.open("w") as sink:
        proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT)
        try:
            while proc.poll() is None:
                if time.monotonic() - start > seconds + 120:
                    raise RuntimeError("the real-time run did not finish")
                hosted = [proc.pid] if form == "host" else []  # the host is launch.py itself
                for pid in hosted + proc_stats.children(proc.pid):
                    name = "host" if pid == proc.pid else proc_stats.node_name(pid)
                    mb = proc_stats.rss_mb(pid)
                    if name is not None and mb is not None:
                        rss.setdefault(name, []).append((time.monotonic() - start, mb))
                time.sleep(2.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    text = log.read_text()
    if proc.returncode != 0:
        raise RuntimeError(f"launch.py exited {proc.returncode}:\n{text[-2000:]}")
    windows = [
        (r["sim_time_s"], r["window"]["late_steps"], r["window"]["latency_p99_us"])
        for r in progress.parse_lines(text, progress.PROGRESS)
    ]
    growth = {}
    for name, series in rss.items():
        settled = [mb for t, mb in series if t >= max(0.2 * seconds, WARM_UP_S)]
        if len(settled) >= 2:
            growth[name] = {
                "settled_mb": round(settled[0], 1),
                "end_mb": round(settled[-1], 1),
                "growth_mb": round(settled[-1] - settled[0], 2),
            }
    p99 = [w[2] for w in windows if w[2] is not None]
    third = max(1, len(p99) // 3)
    first, last = (statistics.median(p99[:third]), statistics.median(p99[-third:])) if p99 else (None, None)
    return {
        "minutes": minutes,
        "form": form,
        "memory": growth,
        "recorded": recorded(bag, rate_hz),
        "windows": len(windows),
        "late_steps": sum(w[1] for w in windows),
        "latency_p99_us_first_third": first,
        "latency_p99_us_last_third": last,
    }


def _whole_periods(gap_ns: int, dt_ns: int) -> bool:
    """``gap_ns`` is a positive whole number of periods, to the nanosecond of rounding."""
    periods = round(gap_ns / dt_ns)
    return periods >= 1 and abs(gap_ns - periods * dt_ns) <= 1


def recorded(bag: Path, rate_hz: float) -> dict[str, Any]:
    """What a real-time bag holds against what the suite sent.

    The host answers every step it takes, so its commands must be one per step, 0 … the
    simulator's last (its final ``steps`` on ``/diagnostics``), without a gap. In the
    processes form a controller answers the states that reach it: the bag must hold at
    least its own count of commands in its last status (one a second, so the commands of
    its last second may come after it). Where the states start is checked in both."""
    run = read_run(bag)
    last: dict[str, Mapping[str, str]] = {}
    for d in run.diagnostics:
        last[d.name] = d.values
    said = sum(int(v["commands"]) for v in last.values() if "commands" in v and "activations" in v)
    last_words = {d.name: f"{d.message} {dict(d.values)}" for d in run.diagnostics}  # each node's last
    sim = next((v for name, v in last.items() if name.endswith("/simulator")), None)
    steps = int(sim["steps"]) if sim is not None else None
    diverged = "" if sim is None else sim.get("diverged", "")
    diverged_at = None if sim is None or not sim.get("diverged_at_s") else float(sim["diverged_at_s"])
    states, commands = run.true_state.t, run.command_t
    stamped = header_stamps(bag, topics.TRUE_STATE)
    dt_ns = round(1e9 / rate_hz)
    indices = [-1] + [round(t * rate_hz) for t in commands]  # from step 0 on
    return {
        "commands_said": said,
        "commands_recorded": len(commands),
        "command_gaps": sum(1 for a, b in itertools.pairwise(indices) if b != a + 1),
        # the stamps are the arm's time (flexlink_sim.simulation.stepping.RealTimeStamps):
        # dt a step exactly, whatever the wall clock did (a state the recorder lost: k dt)
        "stamps_off_dt": sum(1 for a, b in itertools.pairwise(stamped) if not _whole_periods(b - a, dt_ns)),
        "steps": steps,
        "states_recorded": len(states),
        "first_state_s": float(states[0]) if len(states) else None,
        "first_command_s": float(commands[0]) if len(commands) else None,
        "starts_late": run.starts_late,
        "diverged": diverged,
        "diverged_at_s": diverged_at,
        "last_statuses": last_words,
    }


def recording_failures(rec: Mapping[str, Any], form: str) -> list[str]:
    """What :func:`recorded` found missing, one line each."""
    failures = []
    if rec.get("diverged"):  # the cause: the commands after it are missing by design
        failures.append(f"the integration diverged at t = {rec['diverged_at_s']} s: {rec['diverged']}")
    kept = f"{rec['commands_recorded']} commands in the bag"
    if form == "host":
        if rec["steps"] is None or rec["commands_recorded"] != rec["steps"] + 1 or rec["command_gaps"]:
            failures.append(f"{kept} for {rec['steps']} steps ({rec['command_gaps']} gaps)")
    elif not rec["commands_said"] or rec["commands_recorded"] < rec["commands_said"]:
        failures.append(f"{kept}, the controller said it sent {rec['commands_said']}")
    if rec.get("stamps_off_dt"):
        failures.append(f"{rec['stamps_off_dt']} states stamped other than dt after the one before")
    if rec["first_state_s"] != 0.0 or rec["starts_late"]:
        failures.append(f"the bag's states start at {rec['first_state_s']} s, not at step 0")
    return [f"real time: {f}" for f in failures]


def lockstep(experiment: Path, seconds: float, domain_id: int, bag: Path, log: Path) -> dict[str, Any]:
    cmd = [
        sys.executable,
        "-m",
        "flexlink_control.cli.launch",
        str(experiment),
        "--lockstep",
        "--duration",
        f"{seconds:g}",
    ]
    cmd += ["--domain-id", str(domain_id), "--bag", str(bag)]
    with log.open("w") as sink:
        rc = subprocess.run(
            cmd, stdout=sink, stderr=subprocess.STDOUT, timeout=60 * seconds + 300, check=False
        ).returncode
    if rc != 0:
        raise RuntimeError(f"launch.py --lockstep exited {rc}:\n{log.read_text()[-2000:]}")
    run = read_run(bag)
    steps = round(seconds * 1000)
    stamps = [round(t * 1000) for t in run.true_state.t]
    estimates = run.state_estimate
    return {
        "seconds": seconds,
        "steps": steps,
        "true_state": len(stamps),
        "commands": len(run.command_t),
        "estimates": 0 if estimates is None else len(estimates.t),
        "gap_free": stamps == list(range(len(stamps))),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="real-time run length (default 10)")
    parser.add_argument(
        "--lockstep-seconds", type=float, default=120.0, help="simulated lockstep seconds (120)"
    )
    parser.add_argument("--max-growth-mb", type=float, default=20.0, help="RSS growth bound per process [MB]")
    parser.add_argument(
        "--max-latency-rise",
        type=float,
        help="fail if the last third's p99 exceeds the first's by this factor",
    )
    parser.add_argument("--rate-hz", type=float, default=1000.0, help="control rate [Hz] (default 1000)")
    parser.add_argument(
        "--form", choices=("host", "processes"), default="host", help="launch.py's form in real time (host)"
    )
    parser.add_argument("--domain-id", type=int, default=95)
    parser.add_argument(
        "--keep",
        type=Path,
        metavar="DIR",
        help="a new directory to keep the bags and logs in (default: none)",
    )
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if not args.minutes > 0 or not args.lockstep_seconds > 0:
        print("soak: --minutes and --lockstep-seconds must be > 0", file=sys.stderr)
        return 2
    if not 1.0 <= args.rate_hz <= 10_000.0:
        print("soak: --rate-hz must be in [1, 10000]", file=sys.stderr)
        return 2
    failures: list[str] = []
    if args.keep is not None and args.keep.exists():
        print(f"soak: --keep {args.keep} exists already", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="flexlink_soak_") as scratch:
        tmp = scratch if args.keep is None else str(args.keep)
        Path(tmp).mkdir(parents=True, exist_ok=True)
        experiment = chain(Path(tmp), args.rate_hz)
        print(f"soak: real time, {args.minutes:g} min at {args.rate_hz:g} Hz, {args.form} form", flush=True)
        rt = real_time(
            experiment,
            args.minutes,
            args.domain_id,
            Path(tmp) / "realtime.log",
            Path(tmp) / "realtime_bag",
            args.form,
            args.rate_hz,
        )
        lockstep_experiment = chain(Path(tmp), 1000.0)  # its checks count 1 kHz steps
        print(f"soak: lockstep, {args.lockstep_seconds:g} s simulated, recorded", flush=True)
        ls = lockstep(
            lockstep_experiment,
            args.lockstep_seconds,
            args.domain_id,
            Path(tmp) / "lockstep_bag",
            Path(tmp) / "lockstep.log",
        )
    for name, m in rt["memory"].items():
        print(f"memory {name:<24} {m['settled_mb']:>8.1f} → {m['end_mb']:>8.1f} MB ({m['growth_mb']:+.2f})")
        if m["growth_mb"] > args.max_growth_mb:
            failures.append(f"{name} grew {m['growth_mb']:.1f} MB (bound {args.max_growth_mb:g})")
    if not rt["memory"]:
        failures.append("no memory samples of the node processes")
    first, last = rt["latency_p99_us_first_third"], rt["latency_p99_us_last_third"]
    print(f"latency p99 per second, median: first third {first} µs, last third {last} µs")
    print(f"late steps in real time: {rt['late_steps']}")
    if args.max_latency_rise and first and last and last > args.max_latency_rise * first:
        failures.append(f"latency p99 rose from {first:g} to {last:g} µs")
    rec = rt["recorded"]
    print(
        f"real time, recorded: {rec['commands_recorded']} commands ({rec['command_gaps']} gaps; the "
        f"controller said {rec['commands_said']}), {rec['states_recorded']} states for {rec['steps']} "
        f"steps, the first at {rec['first_state_s']} s"
    )
    lost = recording_failures(rec, rt["form"])
    if lost:  # what each node said last: why a controller fell silent, say
        for name, words in rec.get("last_statuses", {}).items():
            print(f"last status of {name}: {words}")
    failures += lost
    counts = f"{ls['true_state']} states, {ls['estimates']} estimates, {ls['commands']} commands"
    print(f"lockstep: {counts} for {ls['steps']} steps")
    for key in ("true_state", "estimates", "commands"):
        if ls[key] != ls["steps"] + 1:
            failures.append(f"lockstep: {ls[key]} {key} for {ls['steps'] + 1} steps")
    if not ls["gap_free"]:
        failures.append("lockstep: the recorded stamps have a gap")
    result = {"realtime": rt, "lockstep": ls, "failures": failures}
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    for f in failures:
        print(f"soak: FAILED: {f}", file=sys.stderr)
    print("soak: " + ("passed" if not failures else f"{len(failures)} check(s) failed"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
