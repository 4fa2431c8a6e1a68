"""What /proc says about a suite's processes: children, node names, CPU time, memory.
Shared by bench.py and soak.py (Linux only)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["children", "cpu_seconds", "node_name", "rss_mb"]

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


def node_name(pid: int) -> str | None:
    """The node a process runs, by its ROS name (``-r __node:=simulator`` → ``simulator``),
    ``launch.py`` for anything else; None if it is gone."""
    try:
        argv = [
            a.decode(errors="replace") for a in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0") if a
        ]
    except OSError:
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
