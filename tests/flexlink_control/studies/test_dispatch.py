"""flexlink_control.studies.dispatch: a study's jobs serially and on a LocalCluster of two worker
processes give the same outcomes; a failing job is retried once and then reported, a job
whose worker is killed is retried on a new worker, and the rest of the study completes;
a cluster left without workers fails the jobs not done instead of waiting forever."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from flexlink_control.studies.dispatch import (
    Cluster,
    DispatchError,
    Job,
    Progress,
    Serial,
    open_backend,
    run_jobs,
)


def square_of_a_draw(seed: int) -> float:
    return float(np.random.default_rng(seed).normal() ** 2)


def fail_always(_seed: int) -> float:
    raise RuntimeError("this job always fails")


def fail_once(marker: str) -> str:
    """Fails (with a ValueError) the first time, when ``marker`` does not exist yet."""
    path = Path(marker)
    if not path.exists():
        path.write_text("failed once")
        raise ValueError("the first attempt fails")
    return "second attempt"


def die_once(marker: str) -> int:
    """Kills its own process (the worker) the first time: SIGKILL, as the OOM killer would."""
    path = Path(marker)
    if not path.exists():
        path.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return os.getpid()


@pytest.fixture(scope="module")
def cluster(importable_by_workers):
    with open_backend(workers=2) as backend:
        yield backend


def _jobs(tmp_path: Path) -> list[Job]:
    return [
        *(Job(f"draw {i}", square_of_a_draw, (i,), cost=1.0) for i in range(6)),
        Job("always fails", fail_always, (0,)),
        Job("fails once", fail_once, (str(tmp_path / "failed"),)),
    ]


@pytest.mark.parametrize("where", ["serial", "cluster"])
def test_outcomes_are_the_same_serial_and_on_two_workers(tmp_path, cluster, where):
    backend = Serial() if where == "serial" else cluster
    lines: list[str] = []
    outcomes = run_jobs(_jobs(tmp_path), backend, log=lines.append)
    by_key = {o.key: o for o in outcomes}
    assert [o.key for o in outcomes] == [j.key for j in _jobs(tmp_path)]  # the jobs' order
    for i in range(6):
        assert by_key[f"draw {i}"].value == square_of_a_draw(i)
        assert by_key[f"draw {i}"].attempts == 1
    failed = by_key["always fails"]
    assert not failed.ok
    assert failed.attempts == 2
    assert "this job always fails" in (failed.error or "")
    assert by_key["fails once"].ok
    assert by_key["fails once"].attempts == 2
    assert by_key["fails once"].value == "second attempt"
    assert any("fails once: attempt 1 failed, retrying" in line for line in lines)
    assert any("always fails: FAILED after 2 attempts" in line for line in lines)
    assert lines[-1].startswith("7/8 done, 0 running, 1 failed")
    if where == "cluster":
        assert {w.split("/")[-1] for o in outcomes if o.ok for w in o.where[-1:]} == {"0", "1"}


def test_a_killed_workers_job_runs_again_and_the_others_complete(tmp_path, cluster):
    jobs = [Job("dies once", die_once, (str(tmp_path / "died"),))]
    jobs += [Job(f"draw {i}", square_of_a_draw, (i,)) for i in range(4)]
    lines: list[str] = []
    outcomes = run_jobs(jobs, cluster, log=lines.append)
    died = outcomes[0]
    assert died.ok, died
    assert died.attempts == 2
    assert died.value != int((tmp_path / "died").read_text())  # a new worker process ran it
    assert any("dies once: attempt 1 failed, retrying" in line and "KilledWorker" in line for line in lines)
    for outcome in outcomes[1:]:  # a job the dying worker held (dask's scheduling) is lost with it
        assert outcome.ok, outcome
        assert outcome.value == square_of_a_draw(int(outcome.key.split()[-1]))
        if outcome.attempts > 1:
            retried = f"{outcome.key}: attempt 1 failed, retrying"
            assert any(retried in line and "KilledWorker" in line for line in lines), lines


def test_a_cluster_left_without_workers_fails_the_jobs_with_the_reason(tmp_path, monkeypatch):
    """A job whose module its worker cannot import (here: created after the worker
    started, on the client's path only) makes the worker close itself; dask would wait
    for a worker forever. After ``no_worker_s`` the jobs not done fail, with the reason."""
    (tmp_path / "client_only_jobs.py").write_text("def twice(x):\n    return 2 * x\n")
    with open_backend(workers=1) as backend:
        assert isinstance(backend, Cluster)
        monkeypatch.syspath_prepend(str(tmp_path))
        import client_only_jobs  # type: ignore[import-not-found]

        backend.no_worker_s = 2.0
        lines: list[str] = []
        jobs = [Job(f"unloadable {i}", client_only_jobs.twice, (i,)) for i in range(2)]
        outcomes = run_jobs(jobs, backend, log=lines.append)
    assert [o.ok for o in outcomes] == [False, False]
    assert all("has had no worker for 2 s" in (o.error or "") for o in outcomes)
    # (a worker that died under its job first gives KilledWorker and the one retry)
    failed = [
        line.split(":")[0] for line in lines if ": FAILED after " in line and "no worker for 2 s" in line
    ]
    assert failed == ["unloadable 0", "unloadable 1"]


def test_progress_counts_and_eta():
    jobs = [Job("a", square_of_a_draw, (0,), cost=1.0), Job("b", square_of_a_draw, (1,), cost=3.0)]
    lines: list[str] = []
    progress = Progress(jobs, lines.append)
    progress.started -= 10.0  # 10 s ago
    assert progress.line(progress.started + 10.0) == "0/2 done, 0 running, 0 failed, 10 s, ETA ?"
    from flexlink_control.studies.dispatch import Outcome

    progress.finished(Outcome("a", value=1.0, attempts=1, wall_s=10.0, where=["here"]))
    # a quarter of the cost in 10 s: 30 s to go
    assert progress.line(progress.started + 10.0) == "1/2 done, 0 running, 0 failed, 10 s, ETA 30 s"
    assert lines == ["a: done in 10.0 s (here)"]
    progress._last = time.monotonic()  # a line was just printed
    progress.update(2)  # the running count changed, but within a second of that line
    assert len(lines) == 1
    progress._last -= 1.5
    progress.update(2)  # the change not yet printed is printed now
    assert lines[-1].startswith("1/2 done, 2 running")
    progress.update(2)
    assert len(lines) == 2


def test_bad_backend_options_are_refused():
    with pytest.raises(DispatchError, match="--workers must be >= 1"), open_backend(workers=0):
        pass
    with (
        pytest.raises(DispatchError, match="cannot connect"),
        open_backend(scheduler="tcp://127.0.0.1:1", connect_s=1.0),
    ):
        pass
    with pytest.raises(ValueError, match="job keys must differ"):
        run_jobs([Job("a", square_of_a_draw, (0,)), Job("a", square_of_a_draw, (1,))], Serial())


def record_start(key: str, path: str) -> str:
    with open(path, "a", encoding="utf-8") as f:
        f.write(key + "\n")
    return key


def test_jobs_go_to_an_existing_scheduler_by_its_address_costliest_first(tmp_path):
    """``--scheduler ADDRESS``: a cluster this study did not start (here a LocalCluster of
    one worker, reached by its address as a remote one would be). Its one worker starts
    the jobs costliest first; the outcomes keep the jobs' order."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as other:
        with open_backend(scheduler=other.scheduler_address) as backend:
            assert backend.describe() == f"on the cluster at {other.scheduler_address} (1 worker)"
            outcomes = run_jobs(_jobs(tmp_path), backend, log=lambda _line: None)
            assert [o.ok for o in outcomes] == [True] * 6 + [False, True]
            assert outcomes[0].value == square_of_a_draw(0)
            order = tmp_path / "order"
            costs = {"short": 1.0, "long": 30.0, "middle": 20.0, "also short": 1.0}
            jobs = [Job(k, record_start, (k, str(order)), cost=c) for k, c in costs.items()]
            assert [o.value for o in run_jobs(jobs, backend, log=lambda _line: None)] == list(costs)
        assert order.read_text().split("\n")[:-1] == ["long", "middle", "short", "also short"]
