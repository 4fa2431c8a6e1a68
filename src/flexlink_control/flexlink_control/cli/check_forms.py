#!/usr/bin/env python3
"""Check that the real-time host is the same suite as the processes form.

    .venv/bin/python scripts/check_forms.py                      # every experiment, 1 s each
    .venv/bin/python scripts/check_forms.py experiments/deluca_force.yaml --duration 5

Each experiment runs twice in lockstep through ``launch.py``, recorded: once in the host
(``--form host``) and once as processes (``--form processes``). The two bags must hold
the same messages, byte for byte and in order, on every topic but ``/diagnostics``
(wall-clock figures). One line per experiment, then a summary; exit 1 if any differs.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from flexlink_msgs_py.bag.reader import topic_digests
from flexlink_msgs_py.runtime.domains import DomainLease

__all__ = ["main"]

LAUNCH = (sys.executable, "-m", "flexlink_control.cli.launch")
#: reports of the wall clock: not part of the comparison
SKIPPED = ("/diagnostics",)


def run(experiment: Path, form: str, duration: float, bag: Path, domain: int) -> None:
    cmd = [*LAUNCH, str(experiment), "--lockstep", "--duration", f"{duration:g}"]
    cmd += ["--bag", str(bag), "--form", form, "--domain-id", str(domain)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited with {out.returncode}:\n{out.stderr[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "experiments", nargs="*", type=Path, help="experiment files (default: experiments/*.yaml)"
    )
    parser.add_argument(
        "--duration", type=float, default=1.0, help="simulated seconds of each run (default 1)"
    )
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error("--duration must be > 0")
    experiments = args.experiments or sorted(Path("experiments").glob("*.yaml"))
    if not experiments:
        parser.error("no experiments given, and none in ./experiments")
    differing = []
    with tempfile.TemporaryDirectory(prefix="flexlink_forms_") as tmp, DomainLease((150, 199)) as domain:
        for experiment in experiments:
            bags = {form: Path(tmp) / f"{experiment.stem}.{form}" for form in ("host", "processes")}
            for form, bag in bags.items():
                run(experiment, form, args.duration, bag, domain)
            host, processes = (topic_digests(bags[f]) for f in ("host", "processes"))
            topics = sorted((set(host) | set(processes)) - set(SKIPPED))
            bad = [t for t in topics if host.get(t) != processes.get(t)]
            messages = sum(processes.get(t, (0, ""))[0] for t in topics)
            verdict = "same" if not bad else "DIFFERENT on " + ", ".join(bad)
            print(f"{experiment.stem}: {len(topics)} topics, {messages} messages: {verdict}", flush=True)
            if bad:
                differing.append(experiment.stem)
    print(f"check_forms: {len(experiments) - len(differing)} of {len(experiments)} experiments the same")
    return 1 if differing else 0


if __name__ == "__main__":
    raise SystemExit(main())
