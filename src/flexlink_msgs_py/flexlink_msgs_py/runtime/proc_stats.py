"""What /proc says about a suite's processes: children, node names, CPU time, memory.
Shared by bench.py and soak.py (Linux only)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["children", "command_line", "cpu_seconds", "node_name", "rss_mb"]

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def children(pid: int) -> list[int]:
    """Direct children of a process."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return out


def command_line(pid: int) -> list[str] | None:
    """A live process's command line, one word per item; None if it is gone. A process
    title (the launcher's forked nodes set one: one string, padded with NULs) is split at
    its spaces."""
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return None
    return [word for arg in raw.split(b"\0") for word in arg.decode(errors="replace").split(" ") if word]


def node_name(pid: int) -> str | None:
    """The node a process runs, by its ROS name (``-r __node:=simulator`` → ``simulator``),
    ``launch.py`` for anything else; None if it is gone."""
    argv = command_line(pid)
    if argv is None:
        return None
    named = [a.split(":=", 1)[1] for a in argv if a.startswith("__node:=")]
    return named[0] if named else "launch.py"


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time [s] of a live process."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def rss_mb(pid: int) -> float | None:
    """Resident memory [MiB] of a live process."""
    try:
        return int(Path(f"/proc/{pid}/statm").read_text().split()[1]) * PAGE_MB
    except OSError:
        return None
