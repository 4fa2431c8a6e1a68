"""The small-deflection model's range of validity: one figure, one bound, used by the
simulator while it runs, by the report and by the studies (pure: no ROS).

The assumed-modes model (5.3, 5.29–5.46) is linear in the deflections: it neglects the
axial shortening of each link's centreline as it bends, u_i = ½∫₀ᴸ w_i′² dx, and with it
the error of the positions of everything beyond (``geometric_stiffness`` keeps u_i in
the kinetic energy, to second order, but the published positions stay linear). Per link
the figures are the tip slope |w_i′(L_i)| [rad] and the tip deflection ratio
|w_i(L_i)| / L_i.

Default bound: w/L ≤ 0.1 and tip slope ≤ 0.15 rad. For a link bent in its first
clamped-free mode, w/L = 0.1 is a tip slope of 0.138 rad and a neglected shortening of
0.58 % of L (u/L = 0.581 (w/L)²), 2.9 mm on a 0.5 m link. Over every mode of the shipped
presets the two bounds together keep u/L below 1.1 % (u/L per slope² is 0.10–0.50, per
(w/L)² 0.58–0.85 for all but link 2's second deluca mode, whose slope bound binds first):
about 1 % of a link is the error we accept in the kinematics. At 0.5 rad (the bound
before the geometric stiffness) the shortening is ~8 % of L: figures there are not the arm's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_sim.model.checks import InvalidValueError
from flexlink_sim.model.kinematics import Kinematics

__all__ = [
    "DEFLECTION_RATIO_BOUND",
    "LOST_TIP_SLOPE",
    "RETURN_FRACTION",
    "TIP_SLOPE_BOUND",
    "Excursion",
    "ValidityBound",
    "ValidityWatch",
    "deflection_figures",
]

FloatArray = NDArray[np.float64]

#: default bound on each link's tip slope |w′(L)| [rad]
TIP_SLOPE_BOUND = 0.15
#: default bound on each link's tip deflection |w(L)| / L [-]
DEFLECTION_RATIO_BOUND = 0.1
#: a tip slope far outside the model [rad]: the model study stops a run there (diverged)
LOST_TIP_SLOPE = 0.5


@dataclass(frozen=True)
class ValidityBound:
    """Where the small-deflection model holds: each link's tip slope and tip deflection
    ratio at most these.

    Raises:
        InvalidValueError: a bound is not finite or not in (0, π/2] (slope), (0, 1] (ratio).
    """

    max_tip_slope: float = TIP_SLOPE_BOUND
    max_deflection_ratio: float = DEFLECTION_RATIO_BOUND

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_tip_slope) and 0.0 < self.max_tip_slope <= np.pi / 2):
            raise InvalidValueError(f"max tip slope must be in (0, π/2] rad, got {self.max_tip_slope}")
        if not (np.isfinite(self.max_deflection_ratio) and 0.0 < self.max_deflection_ratio <= 1.0):
            raise InvalidValueError(
                f"max deflection ratio must be in (0, 1], got {self.max_deflection_ratio}"
            )

    def text(self) -> str:
        return f"tip slope ≤ {self.max_tip_slope:g} rad, w/L ≤ {self.max_deflection_ratio:g}"


def deflection_figures(kinematics: Kinematics, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """|w_i′(L_i)| [rad] and |w_i(L_i)| / L_i of each link, each ``(..., n)`` for q ``(..., N)``."""
    q = np.asarray(q, dtype=float)
    slopes = np.abs(kinematics.tip_slopes(q))
    ratios = np.abs(
        np.stack(
            [
                (q[..., vs] @ phi) / length
                for vs, phi, length in zip(
                    kinematics.v_slices, kinematics.tip_phi, kinematics.lengths, strict=True
                )
            ],
            axis=-1,
        )
    )
    return slopes, ratios


def outside(bound: ValidityBound, slopes: FloatArray, ratios: FloatArray) -> NDArray[np.bool_]:
    """Which samples (rows of ``(T, n)`` figures, or one ``(n,)``) are outside ``bound``."""
    return np.asarray(
        np.any(slopes > bound.max_tip_slope, axis=-1) | np.any(ratios > bound.max_deflection_ratio, axis=-1)
    )


@dataclass(frozen=True)
class Excursion:
    """A change of side: the run left the range (``left``) or came back, at ``step``."""

    left: bool
    step: int
    time_s: float
    link: int  # from 0: the link whose figure is the largest against its bound
    tip_slope: float
    deflection_ratio: float

    def text(self, bound: ValidityBound) -> str:
        """One line; on leaving, the figure past its bound says by how much (a value that
        rounds to its bound is still shown as over it)."""
        figures = f"link {self.link + 1} tip slope {self.tip_slope:.3g} rad, w/L {self.deflection_ratio:.3g}"
        if self.left:
            over = [
                f"{name} {100.0 * (value / limit - 1.0):.2g} % over its bound"
                for name, value, limit in (
                    ("tip slope", self.tip_slope, bound.max_tip_slope),
                    ("w/L", self.deflection_ratio, bound.max_deflection_ratio),
                )
                if value > limit
            ]
            return (
                f"left the small-deflection model at step {self.step} (t = {self.time_s:.3f} s): "
                f"{figures}, {' and '.join(over)} ({bound.text()})"
            )
        return (
            f"back within the small-deflection model at step {self.step} (t = {self.time_s:.3f} s): {figures}"
        )


#: a run that left the range is back only when every figure is below this fraction of its
#: bound: a figure that hovers about its bound is one excursion, not one per crossing
RETURN_FRACTION = 0.95


class ValidityWatch:
    """Checks every state of a run against a :class:`ValidityBound` and keeps the counts.

    A step is outside when a figure exceeds its bound; the run leaves the range at the
    first such step and comes back when every figure is below :data:`RETURN_FRACTION` of
    its bound (hysteresis): one excursion, one report, however often the figure crosses
    the bound in between.

    :meth:`check` costs one small matrix-vector product: the figures are linear in q.
    """

    def __init__(self, kinematics: Kinematics, bound: ValidityBound):
        self.bound = bound
        N, n = kinematics.n_coordinates, kinematics.n_links
        rows = np.zeros((2 * n, N))
        for i, (vs, slope, phi, length) in enumerate(
            zip(
                kinematics.v_slices, kinematics.tip_slope, kinematics.tip_phi, kinematics.lengths, strict=True
            )
        ):
            rows[i, vs] = slope / bound.max_tip_slope
            rows[n + i, vs] = phi / (length * bound.max_deflection_ratio)
        self._rows = rows  # figures over their bounds: outside iff any > 1
        self._kinematics = kinematics
        self.n_links = n
        self.steps_outside = 0
        self.excursions = 0
        self.inside = True
        self.first_left_s: float | None = None
        self._scaled = np.zeros(2 * n)
        self._peak = np.zeros(2 * n)  # the largest scaled figures so far

    @property
    def max_tip_slope(self) -> float:
        """The largest tip slope of any link so far [rad]."""
        return float(self._peak[: self.n_links].max()) * self.bound.max_tip_slope

    @property
    def max_deflection_ratio(self) -> float:
        """The largest w/L of any link so far."""
        return float(self._peak[self.n_links :].max()) * self.bound.max_deflection_ratio

    def check(self, step: int, time_s: float, q: FloatArray) -> Excursion | None:
        """Count the state q ``(N,)`` at ``step``; the :class:`Excursion` if it changed side
        (~2 µs: four array operations while nothing changes)."""
        scaled = np.abs(np.dot(self._rows, q, out=self._scaled), out=self._scaled)
        np.maximum(self._peak, scaled, out=self._peak)
        worst_scaled = float(scaled.max())
        if worst_scaled > 1.0:
            self.steps_outside += 1
        now_inside = worst_scaled <= (RETURN_FRACTION if not self.inside else 1.0)
        if now_inside == self.inside:
            return None
        worst = int(np.argmax(scaled))
        n = self.n_links
        self.inside = now_inside
        if not now_inside:
            self.excursions += 1
            if self.first_left_s is None:
                self.first_left_s = time_s
        link = worst % n
        return Excursion(
            left=not now_inside,
            step=step,
            time_s=time_s,
            link=link,
            tip_slope=float(scaled[link]) * self.bound.max_tip_slope,
            deflection_ratio=float(scaled[n + link]) * self.bound.max_deflection_ratio,
        )

    def values(self) -> dict[str, float | int | str]:
        """The counts and the run's largest figures, for the simulator's status."""
        return {
            "validity_steps_outside": self.steps_outside,
            "validity_excursions": self.excursions,
            "validity_max_tip_slope_rad": round(self.max_tip_slope, 6),
            "validity_max_deflection_ratio": round(self.max_deflection_ratio, 6),
            "validity_first_left_s": "" if self.first_left_s is None else round(self.first_left_s, 6),
            "validity_bound_tip_slope_rad": self.bound.max_tip_slope,
            "validity_bound_deflection_ratio": self.bound.max_deflection_ratio,
        }
