"""Compliant contact surface (seed Eq. 5.47).

``F = K_e η ηᵀ (p − p_e)`` is the force the tip exerts on the surface, with η the unit
normal pointing *into* the surface (from free space into the material); the robot feels
``−F`` (5.42). The seed's law is two-sided; a surface cannot pull, so the force acts
only while the tip penetrates (δ = ηᵀ(p − p_e) > 0) and its normal component is
clipped at zero when the optional damping term would make it pull.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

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

    def __post_init__(self) -> None:
        p = np.asarray(self.point, dtype=float)
        eta = np.asarray(self.normal, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"contact point must be 2 finite numbers, got {self.point!r}")
        norm = float(np.linalg.norm(eta)) if eta.shape == (2,) else 0.0
        if not np.isfinite(norm) or norm < 1e-12:
            raise ValueError(f"contact normal must be a finite non-zero 2-vector, got {self.normal!r}")
        if not (np.isfinite(self.stiffness) and self.stiffness > 0.0):
            raise ValueError(f"contact stiffness must be > 0, got {self.stiffness}")
        if not (np.isfinite(self.damping) and self.damping >= 0.0):
            raise ValueError(f"contact damping must be >= 0, got {self.damping}")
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
