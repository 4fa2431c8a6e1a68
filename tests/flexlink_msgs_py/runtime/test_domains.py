"""flexlink_msgs_py.runtime.domains: ROS domain ids leased per host, without collisions."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.runtime.domains import DomainLease, DomainsExhaustedError, parse_range

HOLDER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from flexlink_msgs_py.runtime.domains import DomainLease
    lease = DomainLease((int(sys.argv[1]), int(sys.argv[2])), lock_dir=Path(sys.argv[3]))
    print(lease.acquire(), flush=True)
    time.sleep(60)
    """
)


def _holder(tmp_path, lo: int, hi: int) -> tuple[subprocess.Popen[str], int]:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(lo), str(hi), str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    return proc, int(proc.stdout.readline())


def test_leases_in_one_process_and_across_processes_never_share_an_id(tmp_path):
    others = [_holder(tmp_path, 10, 14) for _ in range(2)]
    try:
        with DomainLease((10, 14), lock_dir=tmp_path) as a, DomainLease((10, 14), lock_dir=tmp_path) as b:
            ids = [a, b, *(d for _, d in others)]
            assert sorted(ids) == [10, 11, 12, 13]
    finally:
        for proc, _ in others:
            proc.kill()
            proc.wait()


def test_a_killed_holder_frees_its_id_and_a_released_lease_is_free_again(tmp_path):
    proc, held = _holder(tmp_path, 20, 20)
    with pytest.raises(DomainsExhaustedError, match="20-20: all 1 leased"):
        DomainLease((20, 20), wait_s=0.0, lock_dir=tmp_path).acquire()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    lease = DomainLease((20, 20), wait_s=5.0, lock_dir=tmp_path)
    assert lease.acquire() == held == 20
    lease.release()
    assert DomainLease((20, 20), wait_s=0.0, lock_dir=tmp_path).acquire() == 20


def test_a_full_range_waits_for_an_id_to_be_released(tmp_path):
    proc, _ = _holder(tmp_path, 30, 30)
    started = time.monotonic()
    killer = subprocess.Popen(
        [sys.executable, "-c", f"import os,time; time.sleep(1.0); os.kill({proc.pid}, 9)"]
    )
    try:
        with DomainLease((30, 30), lock_dir=tmp_path) as domain:  # no wait_s: until one is free
            assert domain == 30
        assert time.monotonic() - started >= 0.9
    finally:
        killer.wait()
        proc.wait()


@pytest.mark.parametrize("text", ["", "a-b", "5-3", "0-233", "-1", "1-2-3"])
def test_a_bad_range_is_refused(text):
    with pytest.raises(ConfigurationError, match="domain ids"):
        parse_range(text)


def test_a_range_parses():
    assert parse_range("201-232") == (201, 232)
    assert parse_range("7") == (7, 7)
