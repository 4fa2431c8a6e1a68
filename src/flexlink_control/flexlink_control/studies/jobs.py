"""One lockstep run of a study, as a job a worker can run (pure: no rclpy import here).

:func:`run_lockstep` runs ``flexlink-launch --lockstep`` on an experiment file in a
subprocess, in a ROS domain leased for the run (:class:`flexlink_msgs_py.runtime.domains.DomainLease`:
no two runs on a host share one, whichever worker started them), into the bag the study
names. :func:`run_and_measure` also reads the bag and returns the report's metrics of it,
so that only numbers travel back from a worker. Both are used by ``scripts/compare.py``
and ``scripts/sweep.py`` through :mod:`flexlink_control.studies.dispatch`.
"""

from __future__ import annotations

import ctypes
import fcntl
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexlink_control.studies.dispatch import check_visible
from flexlink_msgs_py.errors import ConfigurationError, FlexlinkError
from flexlink_msgs_py.runtime.domains import DEFAULT_RANGE, DomainLease

#: the launcher's command line, as this interpreter runs it (no console script needed)
LAUNCH = (sys.executable, "-m", "flexlink_control.cli.launch")

__all__ = ["LAUNCH", "LockstepRun", "RunFailedError", "clear_bag", "run_and_measure", "run_lockstep"]

#: log lines quoted in a failed run's error
TAIL_LINES = 8


class RunFailedError(FlexlinkError):
    """launch.py exited non-zero (the message has its exit status and the log's tail)."""


@dataclass(frozen=True)
class LockstepRun:
    """Everything one run needs, by path (a worker on another host needs the same paths).

    Attributes:
        name: the run's name (the experiment's).
        experiment: the experiment file.
        bag: the bag directory to write (replaced if it is an earlier run's bag).
        log: launch.py's output goes here.
        duration: simulated seconds.
        processes: each node its own process (``--form processes``; else the real-time
            host, ``--form host``: one process, one loop, the recorder beside it).
        domains: the range the run's domain id is leased from (inclusive).
    """

    name: str
    experiment: Path
    bag: Path
    log: Path
    duration: float
    processes: bool
    domains: tuple[int, int] = DEFAULT_RANGE

    @classmethod
    def of_study(cls, out: Path, name: str, experiment: Path, **options: Any) -> LockstepRun:
        """The run ``name`` of a study writing to ``out``: its bag ``out/bags/<name>``, its log
        ``out/logs/<name>.log``; ``options``: the other fields."""
        return cls(name, experiment, out / "bags" / name, out / "logs" / f"{name}.log", **options)


def clear_bag(bag: Path) -> None:
    """Remove a bag of an earlier run; refuse to remove anything else.

    Raises:
        ConfigurationError: ``bag`` exists and is not a bag (nor an empty directory).
    """
    if not bag.exists():
        return
    if not bag.is_dir() or (any(bag.iterdir()) and not (bag / "metadata.yaml").exists()):
        raise ConfigurationError(f"{bag} exists and is not a bag; move it away")
    shutil.rmtree(bag)


def _partial_bag(bag: Path) -> None:
    """What a failed or killed attempt left: a bag directory without metadata (the recorder
    did not close it), removed so the retry can write it."""
    if bag.is_dir() and not (bag / "metadata.yaml").exists():
        shutil.rmtree(bag)


_LIBC = ctypes.CDLL(None, use_errno=True)
_PR_SET_PDEATHSIG = 1


def _term_with_parent() -> None:  # in the child, between fork and exec: no imports, no locks
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


@contextmanager
def _run_lock(run: LockstepRun) -> Iterator[int]:
    """An exclusive lock on the run (``<log>.lock``), waited for: an attempt whose worker
    was killed may still be closing the bag (its launch.py got SIGTERM), and the retry must
    not clear the directory under it. launch.py inherits the lock, so it is held until it
    exits."""
    fd = os.open(run.log.with_suffix(".lock"), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield fd
    finally:
        os.close(fd)


def run_lockstep(run: LockstepRun) -> dict[str, Any]:
    """Run it; returns ``{name, bag, wall_s, host, domain_id}``.

    launch.py gets SIGTERM if the worker running it dies (it then stops its suite and closes
    the bag), and it holds the run's domain lease and bag lock until it has exited: a
    retry elsewhere never meets it.

    Raises:
        RunFailedError: launch.py exited non-zero.
        DispatchError: the experiment, launch.py or the bag's directory is not there.
    """
    check_visible(run.experiment, run.bag.parent, run.log.parent)
    cmd = [*LAUNCH, str(run.experiment), "--lockstep", "--bag", str(run.bag)]
    cmd += ["--duration", f"{run.duration:g}", "--progress-json"]
    cmd += ["--form", "processes" if run.processes else "host"]
    start = time.monotonic()
    lease = DomainLease(run.domains)
    with _run_lock(run) as run_fd, lease as domain:
        _partial_bag(run.bag)
        clear_bag(run.bag)
        cmd += ["--domain-id", str(domain)]
        assert lease.fd is not None
        with run.log.open("w", encoding="utf-8") as out:
            rc = subprocess.run(
                cmd,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=dict(os.environ),
                pass_fds=(run_fd, lease.fd),
                preexec_fn=_term_with_parent,
            ).returncode
    wall = time.monotonic() - start
    if rc != 0:
        lines = run.log.read_text(encoding="utf-8", errors="replace").splitlines()
        tail = "\n".join(lines[-TAIL_LINES:])
        raise RunFailedError(f"{run.name}: launch.py exited {rc} (log {run.log}):\n{tail}")
    return {
        "name": run.name,
        "bag": str(run.bag),
        "wall_s": wall,
        "host": socket.gethostname(),
        "domain_id": domain,
    }


def run_and_measure(run: LockstepRun) -> dict[str, Any]:
    """:func:`run_lockstep`, then the report's metrics of its bag (``metrics``)."""
    from flexlink_control.studies.report import compute_metrics, describe
    from flexlink_msgs_py.bag.reader import read_run  # the bag reader and matplotlib load only here

    record = run_lockstep(run)
    record["metrics"] = compute_metrics(describe(read_run(run.bag)))
    return record
