"""The Kalman filter's settings and errors (pure and light: no filterpy, no scipy), so the
estimator's parameter table (:mod:`flexlink_estimation.node.spec`) and the launcher
read them without loading the filter. :mod:`flexlink_estimation.kalman.filter` re-exports them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from flexlink_msgs_py.errors import ConfigurationError, FlexlinkError
from flexlink_msgs_py.parameters.table import NONNEGATIVE, POSITIVE, Bound

__all__ = ["DISCRETISATIONS", "MEASUREMENT_SETS", "FilterConfig", "FilterConfigError", "FilterError"]

DISCRETISATIONS = ("tustin", "zoh")
MEASUREMENT_SETS = ("joints", "joints+strain")


class FilterError(FlexlinkError):
    """The filter's numbers broke down (a prediction or update not finite, the covariance
    no longer positive definite); the node restarts the filter and says so."""


class FilterConfigError(FilterError, ConfigurationError):
    """A filter is mis-configured (rates, dimensions, covariances)."""


@dataclass(frozen=True)
class FilterConfig:
    """Filter settings.

    Attributes:
        dt: sample period [s].
        discretisation: ``tustin`` or ``zoh``.
        measurements: ``joints`` (θ, θ̇: 5.83) or ``joints+strain`` (plus w″ and its rate
            at ``gauges``).
        gauges: (link index, x [m]) of each strain gauge (``joints+strain`` only).
        q_theta, q_v: process-noise spectral densities on the joint and modal
            accelerations (white acceleration model; Q = ∫ e^{Aτ} G Qc Gᵀ e^{Aᵀτ} dτ ≈ G Qc Gᵀ dt).
        r_position, r_velocity, r_strain, r_strain_rate: measurement-noise std per channel.
        disturbance_states: estimate a random-walk joint torque d.
        q_disturbance: spectral density of d's random walk [(N·m)²/s].
        p0_theta, p0_v, p0_rate, p0_disturbance: initial standard deviations.
        gate: Mahalanobis gate on the NIS (chi-square value); 0 disables it.
        relinearise: re-evaluate A(q̂), B(q̂) every step (configuration-dependent M);
            False freezes them at q = 0 (cheaper, and worse: see docs/estimation.md).
    """

    dt: float
    discretisation: str = "tustin"
    measurements: str = "joints"
    gauges: tuple[tuple[int, float], ...] = ()
    q_theta: float = 1e-4
    q_v: float = 1e-4
    r_position: float = 1e-3
    r_velocity: float = 1e-3
    r_strain: float = 1e-3
    r_strain_rate: float = 1e-2
    disturbance_states: bool = False
    q_disturbance: float = 1.0
    p0_theta: float = 1e-2
    p0_v: float = 1e-2
    p0_rate: float = 1e-2
    p0_disturbance: float = 1.0
    gate: float = 0.0
    relinearise: bool = True

    #: the valid range of each noise and gate setting (the estimator's parameter table
    #: uses the same bounds)
    BOUNDS: ClassVar[dict[str, Bound]] = {
        **dict.fromkeys(("q_theta", "q_v", "q_disturbance", "gate"), NONNEGATIVE),
        **dict.fromkeys(
            (
                "r_position",
                "r_velocity",
                "r_strain",
                "r_strain_rate",
                "p0_theta",
                "p0_v",
                "p0_rate",
                "p0_disturbance",
            ),
            POSITIVE,
        ),
    }

    def validate(self) -> None:
        if not POSITIVE.contains(self.dt):
            raise FilterConfigError(f"dt must be > 0, got {self.dt}")
        if self.discretisation not in DISCRETISATIONS:
            raise FilterConfigError(
                f"discretisation must be one of {DISCRETISATIONS}, got {self.discretisation!r}"
            )
        if self.measurements not in MEASUREMENT_SETS:
            raise FilterConfigError(
                f"measurements must be one of {MEASUREMENT_SETS}, got {self.measurements!r}"
            )
        if self.measurements == "joints+strain" and not self.gauges:
            raise FilterConfigError("measurements 'joints+strain' needs gauges")
        for name, bound in self.BOUNDS.items():
            value = getattr(self, name)
            if not bound.contains(value):
                raise FilterConfigError(f"{name} must be finite and {bound.text}, got {value}")
