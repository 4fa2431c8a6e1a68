"""Validation of the numeric inputs of the pure core: one helper, clear messages."""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConfigurationError
from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Bound

__all__ = ["InvalidValueError", "check_scalars", "finite_vector", "gain_bound", "gain_vectors"]

FloatArray = NDArray[np.float64]


class InvalidValueError(ConfigurationError):
    """A value given to the core (a gain, a limit, a vector) is not of its valid form."""


def finite_vector(
    name: str,
    value: Sequence[float] | FloatArray | object,
    n: int | None = None,
    minimum: float | None = None,
) -> FloatArray:
    """``value`` as a finite 1-D float array (of ``n`` entries when given, each ≥ ``minimum``
    when given); :class:`InvalidValueError` naming ``name`` otherwise."""
    v = np.asarray(value, dtype=float)
    if v.ndim != 1 or (n is not None and v.shape != (n,)):
        expected = f"{n} entries" if n is not None else "a 1-D array"
        raise InvalidValueError(f"{name} must have {expected}, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidValueError(f"{name} must be finite")
    if minimum is not None and np.any(v < minimum):
        raise InvalidValueError(f"{name} must be >= {minimum:g}")
    return v


def gain_bound(name: str, nonnegative: Collection[str] = ()) -> Bound:
    """The bound :func:`gain_vectors` holds gain ``name`` to: > 0, or ≥ 0 for the names in
    ``nonnegative`` (the controllers' parameter tables use the same)."""
    return NONNEGATIVE if name in nonnegative else POSITIVE


def check_scalars(owner: object, bounds: Mapping[str, Bound]) -> None:
    """Each attribute of ``owner`` named in ``bounds`` lies in its bound (an ``int`` bound's
    attribute must be an integer); :class:`InvalidValueError` naming it otherwise."""
    for name, bound in bounds.items():
        value = getattr(owner, name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidValueError(f"{name} must be a number, got {value!r}")
        if isinstance(bound.lo, int) and isinstance(bound.hi, int) and not isinstance(value, int):
            raise InvalidValueError(f"{name} must be an integer, got {value!r}")
        if not bound.contains(float(value)):
            raise InvalidValueError(f"{name} must be {bound.text}, got {value}")


def gain_vectors(gains: Mapping[str, object], nonnegative: Collection[str] = ()) -> dict[str, FloatArray]:
    """Per-joint gains by name, as float arrays: all 1-D of one length, finite, and > 0
    (≥ 0 for the names in ``nonnegative``); :class:`InvalidValueError` naming the gain otherwise."""
    arrays = {name: np.asarray(value, dtype=float) for name, value in gains.items()}
    first = next(iter(arrays.values()))
    if first.ndim != 1 or any(a.shape != first.shape for a in arrays.values()):
        shapes = ", ".join(f"{name} {a.shape}" for name, a in arrays.items())
        raise InvalidValueError(f"gains {', '.join(arrays)} must be 1-D of equal length, got {shapes}")
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise InvalidValueError(f"gains {name} must be finite")
        bound = gain_bound(name, nonnegative)
        if not all(bound.contains(float(x)) for x in a):
            raise InvalidValueError(f"gains {name} must be {bound.text}")
    return arrays
