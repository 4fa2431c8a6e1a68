"""The estimator's measurement range checks (pure: no ROS import): a measurement beyond
what the arm can give is refused, not used to restart the filter (docs/security.md)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlink_msgs_py.codec.cdr import JointSample

__all__ = ["Limit", "RangeCheck", "beyond"]


@dataclass(frozen=True)
class Limit:
    """The bound of one field of a sample: ``field`` (``position``, ``velocity``,
    ``effort``), what it measures, the bound (a number, or one per name), its unit and
    the bound's name, as the refusal says them."""

    field: str
    what: str
    bound: Any
    unit: str
    name: str


class RangeCheck:
    """The limits of a sample of ``names``, each given once. :meth:`problem` passes a
    sample within them in one comparison (~4.5 µs here, timeit; a comparison per field
    took ~18 µs for the three of a joint measurement) and runs :func:`beyond`, field by
    field, only to say why one is refused (or when a field is missing or of another
    length)."""

    def __init__(self, names: Sequence[str], limits: Sequence[Limit]) -> None:
        self.names, self.limits, self.n = list(names), tuple(limits), len(names)
        self.bound = np.concatenate(
            [np.broadcast_to(np.asarray(limit.bound, dtype=float), (self.n,)) for limit in self.limits]
        )

    def within(self, sample: JointSample) -> bool:
        """Every value of every limited field is within its bound (False also when a field
        is missing or of another length: :meth:`problem` then decides)."""
        values = [getattr(sample, limit.field) for limit in self.limits]
        if any(v is None or len(v) != self.n for v in values):
            return False
        return bool((np.abs(np.concatenate(values)) <= self.bound).all())

    def problem(self, sample: JointSample) -> str | None:
        """Why ``sample`` is beyond what the arm can give, in one line; None if it is not."""
        if self.within(sample):
            return None
        checks = [(m.what, getattr(sample, m.field), m.bound, m.unit, m.name) for m in self.limits]
        return beyond(self.names, checks)


def beyond(names: list[str], checks: Any) -> str | None:
    """The first (name, what, measured, bound, unit, bound's name) of ``checks`` whose
    measured value exceeds its bound (a number, or one per name), said in one line."""
    for what, measured, bound, unit, name in checks:
        if measured is None or not len(measured):
            continue
        over = np.flatnonzero(np.abs(measured) > np.asarray(bound))
        if over.size:
            i = int(over[0])
            most = float(np.broadcast_to(bound, measured.shape)[i])
            return (
                f"{names[i]} {what} {measured[i]:.6g} {unit} beyond {name} "
                f"{most:.6g} {unit}: not what the arm can give"
            )
    return None
