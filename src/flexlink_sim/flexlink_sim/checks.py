"""Validation of the numeric inputs of the pure core: one helper, clear messages."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["finite_vector"]

FloatArray = NDArray[np.float64]


def finite_vector(
    name: str,
    value: Sequence[float] | FloatArray | object,
    n: int | None = None,
    minimum: float | None = None,
) -> FloatArray:
    """``value`` as a finite 1-D float array (of ``n`` entries when given, each ≥ ``minimum``
    when given); ``ValueError`` naming ``name`` otherwise."""
    v = np.asarray(value, dtype=float)
    if v.ndim != 1 or (n is not None and v.shape != (n,)):
        expected = f"{n} entries" if n is not None else "a 1-D array"
        raise ValueError(f"{name} must have {expected}, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite")
    if minimum is not None and np.any(v < minimum):
        raise ValueError(f"{name} must be >= {minimum:g}")
    return v
