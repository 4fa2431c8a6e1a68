#!/usr/bin/env python3
"""Long-run check of the node suite: memory, latency trend, and no lost messages.

    .venv/bin/python scripts/soak.py                       # 10 min real time + 2 min lockstep
    .venv/bin/python scripts/soak.py --minutes 0.6 --lockstep-seconds 3   # what CI runs

1. **Real time**: the §5.3.4.2 chain (simulator → estimator → sliding mode) as separate
   processes for ``--minutes``. Every 2 s the resident memory (RSS) of each node process
   is read from /proc, and each second the simulator logs that second's late steps and
   command-latency p99.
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
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from flexlink_msgs_py.bag.reader import read_run
from flexlink_msgs_py.runtime import proc_stats, progress

ROOT = Path()  # experiments/ is the working directory's (the repository's)

EXPERIMENT = ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml"
#: memory is compared from here on: a node process under load was still importing (its RSS
#: rising from 114 to 162 MB) 4 s after launch in CI
WARM_UP_S = 15.0


def chain(tmp: Path, rate_hz: float = 1000.0) -> Path:
    doc = yaml.safe_load(EXPERIMENT.read_text())
    doc["experiment"].pop("standby", None)
    doc["experiment"]["rate_hz"] = rate_hz
    path = tmp / "chain.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def real_time(experiment: Path, minutes: float, domain_id: int, log: Path) -> dict[str, Any]:
    seconds = 60.0 * minutes
    cmd = [sys.executable, "-m", "flexlink_control.cli.launch", str(experiment), "--duration", f"{seconds:g}"]
    cmd += ["--domain-id", str(domain_id), "--progress-json", "--form", "processes"]  # RSS per node
    rss: dict[str, list[tuple[float, float]]] = {}
    start = time.monotonic()
    with log.open("w") as sink:
        proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT)
        try:
            while proc.poll() is None:
                if time.monotonic() - start > seconds + 120:
                    raise RuntimeError("the real-time run did not finish")
                for pid in proc_stats.children(proc.pid):
                    name, mb = proc_stats.node_name(pid), proc_stats.rss_mb(pid)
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
        "memory": growth,
        "windows": len(windows),
        "late_steps": sum(w[1] for w in windows),
        "latency_p99_us_first_third": first,
        "latency_p99_us_last_third": last,
    }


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
    parser.add_argument("--domain-id", type=int, default=95)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if not args.minutes > 0 or not args.lockstep_seconds > 0:
        print("soak: --minutes and --lockstep-seconds must be > 0", file=sys.stderr)
        return 2
    failures: list[str] = []
    with tempfile.TemporaryDirectory(prefix="flexlink_soak_") as tmp:
        experiment = chain(Path(tmp))
        print(f"soak: real time, {args.minutes:g} min", flush=True)
        rt = real_time(experiment, args.minutes, args.domain_id, Path(tmp) / "realtime.log")
        print(f"soak: lockstep, {args.lockstep_seconds:g} s simulated, recorded", flush=True)
        ls = lockstep(
            experiment, args.lockstep_seconds, args.domain_id, Path(tmp) / "bag", Path(tmp) / "lockstep.log"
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
