"""Command lines run in the test's own process: no interpreter start-up and no imports
to pay (~2–5 s a run). launch.py's host form builds every node here. For what a command
does, not for what the process boundary does (signals, children, the exit code of a
program: those tests run it as a program)."""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass

import pytest

from flexlink_control.cli import launch

__all__ = ["Launched", "launch_here", "main_here"]


@dataclass(frozen=True)
class Launched:
    returncode: int
    stdout: str
    stderr: str


def launch_here(capfd: pytest.CaptureFixture[str], *args: str) -> Launched:
    """``launch.main(args)``, its output read from ``capfd`` (the test's fixture: the
    nodes' own logging writes to the file descriptors); the environment it changes for
    its nodes (``ROS_*``) is put back afterwards."""
    saved = dict(os.environ)
    capfd.readouterr()  # what came before is not the run's
    try:
        rc = launch.main(list(args))
    except SystemExit as exc:  # a usage error (argparse)
        rc = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.environ.clear()
        os.environ.update(saved)
    out = capfd.readouterr()
    return Launched(rc, out.out, out.err)


def main_here(main: Callable[[list[str]], int], *args: str) -> Launched:
    """A command line's ``main(args)`` that spins no node of the test's (a report, a study's
    tables, a tool such as send_trajectory with a node of its own), its output captured; a
    usage error (argparse's SystemExit) is its exit status; the environment it changes
    (``--domain-id`` sets ``ROS_DOMAIN_ID``) is put back afterwards."""
    out, err = io.StringIO(), io.StringIO()
    saved = dict(os.environ)
    with redirect_stdout(out), redirect_stderr(err):
        try:
            rc = main(list(args))
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 1
        finally:
            os.environ.clear()
            os.environ.update(saved)
    return Launched(rc, out.getvalue(), err.getvalue())
