"""The estimator's measurement range checks (pure: no ROS import): a measurement beyond
what the arm can give is refused, not used to restart the filter (docs/security.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlink_msgs_py.codec.cdr import JointSample

__all__ = ["Within", "beyond"]


class Within:
    """Whether every value of a sample's ``fields`` is within its bound, in one comparison
    (~4.5 µs here, timeit; a comparison per field took ~18 µs for the three of a
    joint measurement). False also when a
    field is missing or of another length: :func:`beyond` then decides and says why."""

    def __init__(self, fields: tuple[str, ...], bounds: tuple[Any, ...], n: int) -> None:
        self.fields, self.n = fields, n
        self.bound = np.concatenate([np.broadcast_to(np.asarray(b, dtype=float), (n,)) for b in bounds])

    def __call__(self, sample: JointSample) -> bool:
        values = [getattr(sample, field) for field in self.fields]
        if any(v is None or len(v) != self.n for v in values):
            return False
        return bool((np.abs(np.concatenate(values)) <= self.bound).all())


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
