"""How the launcher's ``--form processes`` starts a node: forked from the launcher, or exec'd.

``exec`` is ``python -m <module> --ros-args …`` in a new interpreter: each node then pays
its imports (numpy, scipy, numba, rclpy and its own modules), 0.6–1.4 s of CPU, and a
suite's four or five nodes pay them at once on the same cores.

``fork`` (the default) imports every node's module once, in the launcher, and forks a
child per node that calls the module's ``main()`` with the same command line: the same
``run_node`` loop, the same process boundary (each node its own PID, session, DDS
participant and signals), without the imports: a 1 s lockstep run of a four-node suite
took 0.67 of the wall time and 0.71 of the CPU of exec'd nodes (paired runs,
docs/performance.md).

A fork copies only the calling thread, so it is safe only where no other thread can hold a
lock the child will need. The launcher has none of its own: no Python thread, no rclpy
context, no DDS participant. It has the threads its libraries start when they are loaded:
LTTng-UST's two listener threads (ros_tracetools, parked waiting for a session daemon)
and OpenBLAS's pool (which parks itself across a fork, ``pthread_atfork``). Fast DDS names
every thread it starts ``dds.…``, and its shared-memory watchdog outlives the participant
that started it. :func:`can_fork` therefore forks only a process with one Python thread
and no ``dds.`` thread (``/proc/self/task/*/comm``): a process that has ever joined a
domain (a test that calls ``launch.main`` beside its own nodes) starts exec'd nodes.
Each forked child is given the node's command line as its process title (``ps``,
``top``, ``/proc/<pid>/cmdline``), with the ROS domain in front, since a forked child's
``/proc/<pid>/environ`` still shows the launcher's.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Protocol

__all__ = [
    "STARTS",
    "ForkedNode",
    "NodeProcess",
    "can_fork",
    "fork_node",
    "process_title",
    "start_node",
]

#: how ``--form processes`` starts a node
STARTS = ("fork", "exec")


class NodeProcess(Protocol):
    """What the launcher needs of a node's process (``subprocess.Popen`` has it)."""

    pid: int
    returncode: int | None

    def poll(self) -> int | None: ...

    def wait(self, timeout: float | None = None) -> int: ...

    def send_signal(self, sig: int) -> None: ...

    def terminate(self) -> None: ...

    def kill(self) -> None: ...


class ForkedNode:
    """A forked child of this process, with ``subprocess.Popen``'s interface: ``returncode``
    is the exit status, or −N when signal N ended it."""

    def __init__(self, pid: int, args: Sequence[str]):
        self.pid = pid
        self.args = list(args)
        self.returncode: int | None = None

    def poll(self) -> int | None:
        """The exit status once the child has ended (it is then reaped), else None."""
        if self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """The exit status, waiting at most ``timeout`` s (``subprocess.TimeoutExpired``)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while (rc := self.poll()) is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout or 0.0)
            time.sleep(0.005)
        return rc

    def send_signal(self, sig: int) -> None:
        """Signal the child, unless it has ended (its PID may be another process's by now)."""
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def can_fork() -> bool:
    """True if this process has one Python thread and no Fast DDS thread (module docstring)."""
    if threading.active_count() != 1:
        return False
    try:
        names = [(task / "comm").read_text() for task in Path("/proc/self/task").iterdir()]
    except OSError:
        return False
    return not any(name.startswith("dds.") for name in names)


def process_title(module: str, argv: Sequence[str], env: Mapping[str, str]) -> str:
    """The command a forked node would have been exec'd with, its domain in front."""
    domain = f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} " if "ROS_DOMAIN_ID" in env else ""
    return f"{domain}{Path(sys.executable).name} -m {module} {shlex.join(argv)}"


def fork_node(
    module: str,
    argv: Sequence[str],
    env: Mapping[str, str],
    prepare: Callable[[], None] = lambda: None,
) -> ForkedNode:
    """Fork a child that runs ``module.main()`` with ``sys.argv = [module, *argv]`` and the
    environment ``env``, in a new session, after ``prepare()`` (as ``Popen``'s
    ``preexec_fn``). The module is imported here first, so the child imports nothing."""
    main = importlib.import_module(module).main
    from setproctitle import setproctitle

    title = process_title(module, argv, env)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        return ForkedNode(pid, [module, *argv])
    rc = 1  # the child: never returns, never runs the launcher's own clean-up
    try:
        os.setsid()
        prepare()
        signal.signal(signal.SIGINT, signal.default_int_handler)  # as a new interpreter has them
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        setproctitle(title)  # first: it needs the environment block as the kernel laid it out
        os.environ.clear()
        os.environ.update(env)
        sys.argv = [module, *argv]
        result = main()
        rc = result if isinstance(result, int) else 0
    except SystemExit as exc:  # as the interpreter ends on it: a message is printed, status 1
        if isinstance(exc.code, int) or exc.code is None:
            rc = exc.code or 0
        else:
            print(exc.code, file=sys.stderr)
    except KeyboardInterrupt:
        rc = 128 + signal.SIGINT
    except BaseException:  # the child's report of its own failure, then its exit status
        traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):  # a closed or broken pipe
                stream.flush()
        os._exit(rc)


def start_node(
    how: str,
    module: str,
    argv: Sequence[str],
    env: Mapping[str, str],
    prepare: Callable[[], None] = lambda: None,
) -> NodeProcess:
    """Start a node's process (``how``: one of :data:`STARTS`); ``fork`` falls back to
    ``exec`` when this process has more than one thread."""
    if how == "fork" and can_fork():
        return fork_node(module, argv, env, prepare)
    cmd = [sys.executable, "-m", module, *argv]
    return subprocess.Popen(cmd, env=dict(env), start_new_session=True, preexec_fn=prepare)
