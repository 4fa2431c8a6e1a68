"""flexlink_control.studies.jobs on a LocalCluster: a worker SIGKILLed in the middle of a
lockstep run. Its launch.py gets SIGTERM and closes its suite, the retry waits for it
(the run's lock), runs in a domain of its own and writes the whole bag; nothing is left
running."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

from ros_harness import fresh_domain_id
from rosbags.rosbag2 import Reader

from flexlink_control.studies.dispatch import Job, open_backend, run_jobs
from flexlink_control.studies.jobs import LockstepRun, run_lockstep

ROOT = Path(__file__).resolve().parents[2]


def run_and_die_once(run: LockstepRun, marker: str) -> dict:
    """The first time: SIGKILL this worker once launch.py's suite is stepping."""
    if not Path(marker).exists():
        Path(marker).write_text(str(os.getpid()))

        def kill_when_stepping() -> None:
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline:
                if run.log.exists() and '"sim_time_s"' in run.log.read_text(errors="replace"):
                    break
                time.sleep(0.02)
            os.kill(os.getpid(), signal.SIGKILL)

        threading.Thread(target=kill_when_stepping, daemon=True).start()
    return run_lockstep(run)


def test_a_worker_killed_mid_run_leaves_no_suite_and_the_retry_writes_the_bag(
    tmp_path, importable_by_workers
):
    (tmp_path / "bags").mkdir()
    (tmp_path / "logs").mkdir()
    experiment = tmp_path / "deluca_energy.yaml"  # a path of this test's own: pgrep finds its processes
    experiment.write_text((ROOT / "experiments" / "deluca_energy.yaml").read_text())
    first = fresh_domain_id(span=2)
    run = LockstepRun(
        name="deluca_energy",
        experiment=experiment,
        bag=tmp_path / "bags" / "deluca_energy",
        log=tmp_path / "logs" / "deluca_energy.log",
        duration=4.0,
        processes=False,
        domains=(first, first + 1),
    )
    lines: list[str] = []
    with open_backend(workers=2) as backend:
        (outcome,) = run_jobs(
            [Job(run.name, run_and_die_once, (run, str(tmp_path / "killed")))], backend, lines.append
        )
    assert outcome.ok, (outcome.error, lines)
    assert outcome.attempts == 2
    assert any("attempt 1 failed, retrying" in line and "KilledWorker" in line for line in lines), lines
    assert outcome.value["domain_id"] in (first, first + 1)
    with Reader(run.bag) as reader:
        states = [c for c in reader.connections if c.topic == "/joint_states"]
        assert sum(c.msgcount for c in states) == 4001  # every step of the retry, 0 … 4 s
    leftover = subprocess.run(["pgrep", "-f", str(experiment)], capture_output=True, text=True)
    assert leftover.stdout == "", leftover.stdout  # the killed attempt's launch.py is gone
