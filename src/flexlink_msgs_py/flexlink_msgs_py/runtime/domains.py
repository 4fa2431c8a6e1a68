"""ROS domain ids leased per host, so runs started side by side never share one (pure).

A study runs many suites at once, in the worker processes of a dask cluster or in any
processes on one host. Each run takes a :class:`DomainLease`: an exclusive, non-blocking
``flock`` on ``<lock_dir>/<id>.lock`` for the first free id of a range, held until the
run ends. The kernel releases the lock when its holder exits, however it exits
(SIGKILL included), so a killed worker never leaks an id. Runs on different hosts do not
meet whatever their ids: a suite's discovery stays on its host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, which ``scripts/launch.py`` sets).

The default range, 201-232, is above the ids the test harness and most users take (0 by
default, the tests 1-200) and ends at 232, the last id Fast DDS's port mapping allows.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
from pathlib import Path
from types import TracebackType

from flexlink_msgs_py.errors import ConfigurationError

__all__ = ["DEFAULT_RANGE", "MAX_DOMAIN_ID", "DomainLease", "DomainsExhaustedError", "parse_range"]

MAX_DOMAIN_ID = 232
DEFAULT_RANGE = (201, 232)


class DomainsExhaustedError(ConfigurationError):
    """Every id of the range stayed leased for the whole wait."""


def default_lock_dir() -> Path:
    return Path(tempfile.gettempdir()) / "flexlink-domain-leases"


def parse_range(text: str) -> tuple[int, int]:
    """``"A-B"`` (inclusive) or ``"A"`` → (A, B), checked against 0..232.

    Raises:
        ConfigurationError: not of that form, out of 0..232, or A > B.
    """
    parts = text.split("-")
    try:
        if len(parts) not in (1, 2):
            raise ValueError
        lo, hi = int(parts[0]), int(parts[-1])
    except ValueError:
        raise ConfigurationError(f"domain ids: expected A-B or A (0-{MAX_DOMAIN_ID}), got {text!r}") from None
    if not 0 <= lo <= hi <= MAX_DOMAIN_ID:
        raise ConfigurationError(f"domain ids: need 0 <= A <= B <= {MAX_DOMAIN_ID}, got {text!r}")
    return lo, hi


class DomainLease:
    """The first free ROS domain id of ``id_range`` (inclusive), held until :meth:`release`
    (or the end of a ``with`` block, or the process).

    Args:
        id_range: (first, last) ids to choose from.
        wait_s: how long to wait for an id when all are taken [s]; None: until one is
            free (a run waits for another to end).
        lock_dir: where the lock files live (one per host: the default is the temp dir).
    """

    def __init__(
        self,
        id_range: tuple[int, int] = DEFAULT_RANGE,
        wait_s: float | None = None,
        lock_dir: Path | None = None,
    ):
        lo, hi = id_range
        if not 0 <= lo <= hi <= MAX_DOMAIN_ID:
            raise ConfigurationError(
                f"domain ids: need 0 <= first <= last <= {MAX_DOMAIN_ID}, got {id_range}"
            )
        self.id_range = (lo, hi)
        self.wait_s = wait_s
        self.lock_dir = lock_dir or default_lock_dir()
        self.domain_id: int | None = None
        self._fd: int | None = None

    def acquire(self) -> int:
        """Take an id; returns it.

        Raises:
            DomainsExhaustedError: none was free within ``wait_s``.
        """
        if self.domain_id is not None:
            return self.domain_id
        self.lock_dir.mkdir(parents=True, exist_ok=True)
        lo, hi = self.id_range
        deadline = None if self.wait_s is None else time.monotonic() + self.wait_s
        while True:
            for domain in range(lo, hi + 1):
                fd = os.open(self.lock_dir / f"{domain}.lock", os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    continue
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._fd, self.domain_id = fd, domain
                return domain
            if deadline is not None and time.monotonic() >= deadline:
                raise DomainsExhaustedError(
                    f"domain ids {lo}-{hi}: all {hi - lo + 1} leased on this host for {self.wait_s:g} s "
                    f"(locks in {self.lock_dir}); give a wider range"
                )
            time.sleep(0.2)

    @property
    def fd(self) -> int | None:
        """The lock's file descriptor while held: pass it to a child process
        (``subprocess.run(..., pass_fds=[fd])``) and the id stays leased until the child
        has exited too."""
        return self._fd

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
        self._fd, self.domain_id = None, None

    def __enter__(self) -> int:
        return self.acquire()

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
