"""tests/conftest.py: the tests that run the host in their process come after every other
test of their worker, and a harness made after a host refuses to start."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
pytestmark = pytest.mark.process  # pytest and an interpreter of their own


def test_host_in_process_tests_are_collected_after_all_others():
    files = [
        TESTS / "scripts" / "test_experiments.py",
        TESTS / "flexlink_msgs_py" / "runtime" / "test_hosting.py",
    ]
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "--collect-only",
            "-q",
            "-p",
            "no:xdist",
            "-m",
            "host_in_process or ros",
        ]
        + [str(f) for f in files],
        capture_output=True,
        text=True,
        cwd=TESTS.parent,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    ids = [line for line in out.stdout.splitlines() if "::" in line]
    hosts = [
        i for i, nodeid in enumerate(ids) if "test_shipped_experiment_runs_briefly_through_launch" in nodeid
    ]
    others = [i for i, nodeid in enumerate(ids) if "test_hosting.py" in nodeid]
    assert hosts, ids
    assert others, ids
    assert max(others) < min(hosts)  # test_hosting.py's nodes match each other: before any host


def test_a_harness_made_after_a_host_refuses_with_the_reason(tmp_path):
    program = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(TESTS / "integration")!r})
        from pathlib import Path
        from flexlink_msgs_py.runtime import fastdds
        from ros_harness import RosHarness
        fastdds.use_host_profile(Path({str(tmp_path)!r}))
        try:
            RosHarness()
        except RuntimeError as exc:
            print(exc)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", program],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        env=dict(os.environ),
    )
    assert out.returncode == 0, out.stderr
    assert "Fast DDS keeps the host's profile" in out.stdout
