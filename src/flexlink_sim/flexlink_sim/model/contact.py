"""Compliant contact surface (seed Eq. 5.47).

``F = K_e η ηᵀ (p − p_e)`` is the force the tip exerts on the surface, with η the unit
normal pointing *into* the surface (from free space into the material); the robot feels
``−F`` (5.42). The seed's law is two-sided; a surface cannot pull, so the force acts
only while the tip penetrates (δ = ηᵀ(p − p_e) > 0) and its normal component is
clipped at zero when the optional damping term would make it pull.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Bound
from flexlink_sim.model.checks import InvalidValueError

__all__ = ["ContactSurface"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactSurface:
    """A plane through ``point`` with inward unit normal ``normal``.

    Attributes:
        point: p_e, a point of the surface in the base frame, shape ``(2,)`` [m].
        normal: η, shape ``(2,)``; normalised on construction.
        stiffness: K_e [N/m], > 0.
        damping: B_e [N·s/m], ≥ 0.
    """

    point: FloatArray
    normal: FloatArray
    stiffness: float
    damping: float = 0.0
    _eta: FloatArray = field(init=False, repr=False, compare=False)
    #: valid K_e and B_e (the nodes' parameter tables use these too)
    STIFFNESS: ClassVar[Bound] = POSITIVE
    DAMPING: ClassVar[Bound] = NONNEGATIVE

    def __post_init__(self) -> None:
        p = np.asarray(self.point, dtype=float)
        eta = np.asarray(self.normal, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise InvalidValueError(f"contact point must be 2 finite numbers, got {self.point!r}")
        norm = float(np.linalg.norm(eta)) if eta.shape == (2,) else 0.0
        if not np.isfinite(norm) or norm < 1e-12:
            raise InvalidValueError(f"contact normal must be a finite non-zero 2-vector, got {self.normal!r}")
        if not self.STIFFNESS.contains(self.stiffness):
            raise InvalidValueError(f"contact stiffness must be {self.STIFFNESS.text}, got {self.stiffness}")
        if not self.DAMPING.contains(self.damping):
            raise InvalidValueError(f"contact damping must be {self.DAMPING.text}, got {self.damping}")
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "_eta", eta / norm)

    @property
    def unit_normal(self) -> FloatArray:
        return self._eta

    def penetration(self, p: FloatArray) -> float:
        """δ = ηᵀ (p − p_e) [m]; positive inside the surface."""
        return float(self._eta @ (p - self.point))

    def force(self, p: FloatArray, p_dot: FloatArray) -> FloatArray:
        """Force of the tip on the surface (5.47 with damping), shape ``(2,)`` [N]."""
        delta = self.penetration(p)
        if delta <= 0.0:
            return np.zeros(2)
        f_n = self.stiffness * delta + self.damping * float(self._eta @ p_dot)
        return max(f_n, 0.0) * self._eta
