"""From joined inputs to one saturated command (pure: no ROS import).

:class:`InputTracker` joins a controller's inputs by stamp
(:class:`~flexlink_msgs_py.runtime.stamp_join.StampJoin`) and keeps the newest complete
:class:`~flexlink_control.laws.protocol.Sample`: one answer per new stamp, nothing older.
:func:`command_torque` asks the law for τ and saturates it; a law that fails or returns
a non-finite torque gives zero torque and the reason, never an exception in the loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.protocol import Controller, Reference, Sample
from flexlink_msgs_py.errors import FlexlinkError
from flexlink_msgs_py.runtime.stamp_join import StampJoin

__all__ = ["Command", "InputTracker", "command_torque"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Command:
    """τ to publish [N·m] ``(n,)``; whether saturation clipped it; why the law failed."""

    tau: FloatArray
    saturated: bool = False
    error: str | None = None


def command_torque(law: Controller, sample: Sample, reference: Reference, limit: FloatArray) -> Command:
    """The law's torque, clipped to ±``limit``; zero torque with the reason if it fails."""
    try:
        tau = law.compute(sample, reference).tau
        if not np.all(np.isfinite(tau)):
            raise FloatingPointError(f"non-finite torque {tau}")
    except (FloatingPointError, np.linalg.LinAlgError, FlexlinkError) as exc:
        return Command(np.zeros(limit.shape), error=str(exc))
    clipped = np.clip(tau, -limit, limit)
    return Command(clipped, saturated=bool(np.any(clipped != tau)))


class InputTracker:
    """The newest complete sample of a controller's inputs (``kinds`` of
    :data:`~flexlink_control.laws.protocol.INPUTS`), by stamp [ns]."""

    def __init__(self, kinds: Sequence[str], n_joints: int, max_pending: int = 64):
        self.join: StampJoin[Any] = StampJoin(kinds, max_pending)
        self.n_joints = n_joints
        self.latest: tuple[int, Sample] | None = None

    def offer(self, kind: str, stamp: int, item: Any) -> tuple[int, Sample] | None:
        """One input (with ``position``/``velocity`` arrays); the new newest sample once its
        stamp is complete, None otherwise. A stamp not newer than the newest is dropped."""
        if self.latest is not None and stamp <= self.latest[0]:
            return None  # older than what we have (or a duplicate): one answer per new stamp
        joined = self.join.offer(kind, stamp, item)
        if joined is None:
            return None
        self.latest = (stamp, Sample.from_inputs(stamp * 1e-9, joined, self.n_joints))
        return self.latest

    @property
    def holds_anything(self) -> bool:
        return self.latest is not None or len(self.join) > 0

    def forget(self) -> None:
        """Time jumped: nothing pending or newest any more."""
        self.latest = None
        self.join.clear()
