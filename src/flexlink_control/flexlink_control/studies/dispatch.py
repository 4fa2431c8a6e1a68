"""The independent runs of a study, one after another or on a dask.distributed cluster (pure).

A study (``scripts/compare.py``, ``scripts/montecarlo.py``, ``scripts/sweep.py``) is a
list of :class:`Job`: a function of the library and its arguments, each independent of
the others. :func:`run_jobs` runs them on a :class:`Backend`:

- :class:`Serial`: in this process, in order (``--serial``);
- :class:`Cluster`: submitted to a ``distributed.Client``, on a LocalCluster sized to
  this machine (:func:`open_backend`: one single-threaded worker process per CPU) or on
  an existing cluster (``--scheduler ADDRESS``).

Either way every job runs the same function on the same arguments, so a study's results
do not depend on where it ran (the lockstep runs are deterministic). A job that raises,
or whose worker dies under it, is run once more (``retries``); if it fails again it is
reported as failed and the others still run. While it runs, a line gives the jobs done,
running and failed and an ETA (from the cost of what is done, in the job's own unit:
simulated seconds).

On a LocalCluster the workers keep glibc's own malloc trimming (dask's 64 KiB threshold
made the Monte Carlo loop 1.8x slower), and the scheduler is told to give each
single-threaded worker one task at a time (``worker-saturation`` 1.0: a task is
"running" when it is on a worker) and to report a killed worker's task at once
(``allowed-failures`` 0), so that the one retry here is the only one. An existing
scheduler keeps its own settings (dask retries a killed worker's task up to its
``allowed-failures``, 3 by default, before this retry). Jobs on a cluster read and write
files by path: its workers need the study's files on a shared filesystem
(:func:`check_visible`), and the job's functions importable (this package installed). A
cluster left without workers for a minute fails the jobs not done, with the reason.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from flexlink_msgs_py.errors import ConfigurationError, FlexlinkError

__all__ = [
    "Backend",
    "Cluster",
    "DispatchError",
    "Job",
    "Outcome",
    "Progress",
    "Serial",
    "add_backend_arguments",
    "check_visible",
    "host_cpus",
    "open_backend",
    "run_for_command_line",
    "run_jobs",
]


class DispatchError(ConfigurationError):
    """A backend could not be opened (a bad scheduler address), or a job's files are not
    visible where it runs."""


@dataclass(frozen=True)
class Job:
    """One independent run: ``fn(*args)``, named ``key`` (unique in a study), with a
    ``cost`` in any unit shared by the study's jobs (for the ETA)."""

    key: str
    fn: Callable[..., Any]
    args: tuple[Any, ...] = ()
    cost: float = 1.0


@dataclass
class Outcome:
    """What became of a job: its ``value`` and the wall time of the attempt that gave it
    [s], or the ``error`` of its last attempt."""

    key: str
    value: Any = None
    error: str | None = None
    attempts: int = 0
    wall_s: float = 0.0
    where: list[str] = field(default_factory=list)  # host/worker of each attempt

    @property
    def ok(self) -> bool:
        return self.error is None


def host_cpus() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def check_visible(*paths: Path) -> None:
    """Raise :class:`DispatchError` unless every path exists here (a job's first call on a
    worker: a cluster without the study's files on a shared filesystem fails clearly)."""
    for path in paths:
        if not path.exists():
            raise DispatchError(
                f"{path} does not exist on {socket.gethostname()}: the workers of a cluster need the "
                "study's files (the repository, the experiments, --out) at the same paths"
            )


class Progress:
    """Counts and the ETA line; ``log`` gets each line (at most every ``every_s`` unless
    a job ended)."""

    def __init__(self, jobs: Sequence[Job], log: Callable[[str], None], every_s: float = 10.0):
        self.total = len(jobs)
        self.cost = {j.key: j.cost for j in jobs}
        self.total_cost = sum(self.cost.values()) or 1.0
        self.done = self.failed = self.running = 0
        self.cost_done = 0.0
        self.log = log
        self.every_s = every_s
        self.started = time.monotonic()
        self._last = 0.0
        self._printed_running = 0

    def eta_s(self, now: float) -> float | None:
        if self.cost_done <= 0.0:
            return None
        return (now - self.started) * (self.total_cost - self.cost_done) / self.cost_done

    def line(self, now: float) -> str:
        eta = self.eta_s(now)
        left = self.total - self.done - self.failed
        eta_text = "" if not left else ", ETA ?" if eta is None else f", ETA {eta:.0f} s"
        return (
            f"{self.done}/{self.total} done, {self.running} running, {self.failed} failed, "
            f"{now - self.started:.0f} s{eta_text}"
        )

    def update(self, running: int, force: bool = False) -> None:
        now = time.monotonic()
        changed = running != self._printed_running
        self.running = running
        if force or (changed and now - self._last >= 1.0) or now - self._last >= self.every_s:
            self._last = now
            self._printed_running = running
            self.log(self.line(now))

    def finished(self, outcome: Outcome) -> None:
        self.cost_done += self.cost[outcome.key]
        if outcome.ok:
            self.done += 1
            self.log(f"{outcome.key}: done in {outcome.wall_s:.1f} s ({outcome.where[-1]})")
        else:
            self.failed += 1
            tries = f"{outcome.attempts} attempt{'s' * (outcome.attempts != 1)}"
            self.log(f"{outcome.key}: FAILED after {tries}: {outcome.error}")


class Backend(Protocol):
    def describe(self) -> str: ...

    def run(self, jobs: Sequence[Job], retries: int, progress: Progress) -> list[Outcome]: ...


def _attempt_error(exc: BaseException) -> str:
    if isinstance(exc, FlexlinkError):
        return str(exc)
    last = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return last


class Serial:
    """Every job in this process, in order."""

    def describe(self) -> str:
        return "serially in this process"

    def run(self, jobs: Sequence[Job], retries: int, progress: Progress) -> list[Outcome]:
        out = []
        for job in jobs:
            outcome = Outcome(job.key)
            while outcome.attempts <= retries:
                outcome.attempts += 1
                outcome.where.append(socket.gethostname())
                progress.update(1, force=outcome.attempts == 1)
                start = time.monotonic()
                try:
                    outcome.value, outcome.error = job.fn(*job.args), None
                    outcome.wall_s = time.monotonic() - start
                    break
                except Exception as exc:  # a job's failure is reported, the study goes on
                    outcome.error = _attempt_error(exc)
                    if outcome.attempts <= retries:
                        progress.log(
                            f"{job.key}: attempt {outcome.attempts} failed, retrying: {outcome.error}"
                        )
            progress.finished(outcome)
            progress.update(0, force=True)
            out.append(outcome)
        return out


class Cluster:
    """Jobs submitted to a ``distributed.Client``. When the cluster has had no worker for
    ``no_worker_s`` [s], the jobs not done fail with the reason (a worker that cannot load
    a job, e.g. its module is missing there, closes itself, and dask would wait for a
    worker forever)."""

    def __init__(self, client: Any, what: str, no_worker_s: float = 60.0):
        self.client = client
        self.what = what
        self.no_worker_s = no_worker_s

    def describe(self) -> str:
        return self.what

    def _count(self) -> tuple[int, int] | None:
        """(tasks running, workers) now; None if the scheduler did not answer (it is busy,
        or a worker is coming back)."""
        try:
            threads = self.client.nthreads()
            processing = self.client.processing()
        except Exception:
            return None
        return sum(min(len(keys), threads.get(w, 1)) for w, keys in processing.items()), len(threads)

    def _running(self) -> int:
        count = self._count()
        return 0 if count is None else count[0]

    def run(self, jobs: Sequence[Job], retries: int, progress: Progress) -> list[Outcome]:
        from distributed import as_completed

        outcomes = {j.key: Outcome(j.key) for j in jobs}
        by_key = {j.key: j for j in jobs}

        # the costliest first, ties in the jobs' order (dask runs higher priorities first):
        # the study's last jobs are its short ones, so the workers finish close together
        order = sorted(jobs, key=lambda j: -j.cost)
        priority = {j.key: len(order) - rank for rank, j in enumerate(order)}

        def submit(job: Job) -> Any:
            outcomes[job.key].attempts += 1
            attempt = outcomes[job.key].attempts
            return self.client.submit(
                _located,
                job.fn,
                *job.args,
                key=f"{job.key}-attempt-{attempt}",
                pure=False,
                retries=0,
                priority=priority[job.key],
            )

        futures = {submit(j): j.key for j in order}
        pending = as_completed(list(futures), with_results=False)
        progress.update(self._running(), force=True)
        workers, workers_seen = 1, time.monotonic()  # workers: at the last count
        while futures:
            batch = pending.next_batch(block=False)
            if not batch:
                time.sleep(0.2)
                count = self._count()
                if count is not None:
                    progress.update(count[0])
                    workers = count[1]
                if workers > 0:
                    workers_seen = time.monotonic()
                elif time.monotonic() - workers_seen > self.no_worker_s:
                    self._give_up(futures, outcomes, progress)
                continue
            for future in batch:
                key = futures.pop(future)
                outcome = outcomes[key]
                try:
                    where, wall, value = future.result()
                    outcome.where.append(where)
                    outcome.value, outcome.error, outcome.wall_s = value, None, wall
                except Exception as exc:  # the job raised, or its worker died (KilledWorker)
                    outcome.where.append("?")
                    outcome.error = _attempt_error(exc)
                    if outcome.attempts <= retries:
                        progress.log(f"{key}: attempt {outcome.attempts} failed, retrying: {outcome.error}")
                        again = submit(by_key[key])
                        futures[again] = key
                        pending.add(again)
                        continue
                progress.finished(outcome)
                progress.update(self._running(), force=True)
        return [outcomes[j.key] for j in jobs]

    def _give_up(self, futures: dict[Any, str], outcomes: dict[str, Outcome], progress: Progress) -> None:
        """No worker for ``no_worker_s``: every job not done fails, and is reported."""
        reason = (
            f"the cluster has had no worker for {self.no_worker_s:g} s (a worker that cannot "
            "load a job, e.g. its module is not installed there, closes itself: see the "
            "workers' logs)"
        )
        self.client.cancel(list(futures))
        for key in sorted(futures.values(), key=list(outcomes).index):
            outcomes[key].error = reason
            progress.finished(outcomes[key])
        futures.clear()


def _located(fn: Callable[..., Any], *args: Any) -> tuple[str, float, Any]:
    """``fn(*args)`` on a worker, with where it ran and how long it took [s]."""
    from distributed import get_worker

    try:
        name = f"{socket.gethostname()}/{get_worker().name}"
    except ValueError:
        name = socket.gethostname()
    start = time.monotonic()
    value = fn(*args)
    return name, time.monotonic() - start, value


def run_jobs(
    jobs: Sequence[Job], backend: Backend, log: Callable[[str], None] = print, retries: int = 1
) -> list[Outcome]:
    """Run every job on ``backend``; outcomes in the order of ``jobs``."""
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"job keys must differ, got {keys}")
    progress = Progress(jobs, log)
    return backend.run(jobs, retries, progress)


def add_backend_arguments(parser: Any) -> None:
    """``--serial``, ``--scheduler ADDRESS``, ``--workers N`` on an argparse parser."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--serial", action="store_true", help="run the jobs one after another in this process")
    group.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing dask scheduler (e.g. tcp://10.0.0.5:8786)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        help=f"worker processes of the LocalCluster (default: one per CPU, here {host_cpus()})",
    )


def run_for_command_line(
    program: str, args: Any, jobs: Sequence[Job], header: Callable[[str], str]
) -> tuple[list[Outcome], str]:
    """A script's study: the backend its ``args`` ask for (:func:`add_backend_arguments`),
    ``program: header(where)`` printed, the jobs run with their progress printed as
    ``program: …``; returns the outcomes and where they ran.

    Raises:
        DispatchError: as :func:`open_backend`.
    """

    def say(text: str) -> None:
        print(f"{program}: {text}", flush=True)

    with open_backend(args.serial, args.scheduler, args.workers) as backend:
        where = backend.describe()
        say(header(where))
        return run_jobs(jobs, backend, log=say), where


@contextmanager
def open_backend(
    serial: bool = False, scheduler: str | None = None, workers: int | None = None, connect_s: float = 10.0
) -> Iterator[Backend]:
    """The backend a command line asked for, closed (a LocalCluster stopped) at the end;
    ``connect_s``: how long to try to reach ``scheduler``.

    Raises:
        DispatchError: ``workers`` < 1, or the scheduler cannot be reached.
    """
    if workers is not None and workers < 1:
        raise DispatchError(f"--workers must be >= 1, got {workers}")
    if serial:
        yield Serial()
        return
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{connect_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise DispatchError(f"--scheduler {scheduler}: cannot connect: {exc}") from exc
        try:
            count = len(client.nthreads())
            yield Cluster(client, f"on the cluster at {scheduler} ({count} worker{'s' * (count != 1)})")
        finally:
            client.close()
        return
    count = workers or host_cpus()
    config = {
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.scheduler.allowed-failures": 0,
        "distributed.admin.system-monitor.gil.enabled": False,
        # dask sets MALLOC_TRIM_THRESHOLD_=65536 in its workers: glibc then hands freed
        # memory back to the kernel on every large free, and the Monte Carlo loop (many
        # short-lived arrays a step) ran 1.8x slower in a worker than here (7.2 s vs 4.0 s
        # for 256 arms, 10 s). None unsets it: glibc's own adaptive threshold.
        "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    }
    with dask.config.set(config):
        cluster = LocalCluster(
            n_workers=count,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: two studies on one host do not clash
            silence_logs=50,  # logging.CRITICAL: a failed job is reported by run_jobs
        )
        client = Client(cluster)
        try:
            yield Cluster(client, f"on a LocalCluster of {count} worker processes")
        finally:
            client.close()
            cluster.close()
