"""The interface every flexlink control law implements (pure: no ROS).

A controller node turns messages into a :class:`Sample` and a :class:`Reference`, asks
the law for a :class:`ControlOutput`, saturates it and publishes it. Laws say which
inputs they need (:attr:`Controller.inputs`):

* ``"state"``: the full generalised state q, q̇ (``state_estimate`` or ``sim/true_state``);
* ``"joints"``: measured θ, θ̇ only (``joint_states``);
* ``"strain"``: measured strain w″ at one gauge per link (``strain``).

:meth:`Controller.reset` is called on every activation, so a law starts from the
current state with its internal states (integrals, inverse-kinematics iterates) cleared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import FlexlinkError
from flexlink_sim.model.checks import finite_vector

__all__ = ["INPUTS", "ControlOutput", "Controller", "LawError", "Reference", "Sample"]

FloatArray = NDArray[np.float64]
INPUTS = ("state", "joints", "strain")


class LawError(FlexlinkError):
    """A law cannot compute a torque from this sample (an input it needs is missing, time
    went backwards); the node commands zero torque and reports it."""


@dataclass(frozen=True)
class Reference:
    """Desired joint motion θ_d [rad], θ̇_d [rad/s], θ̈_d [rad/s²], each ``(n,)``."""

    theta: FloatArray
    theta_dot: FloatArray
    theta_ddot: FloatArray

    def __post_init__(self) -> None:
        theta = finite_vector("theta_d", self.theta)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "theta_dot", finite_vector("theta_d_dot", self.theta_dot, theta.size))
        object.__setattr__(self, "theta_ddot", finite_vector("theta_d_ddot", self.theta_ddot, theta.size))

    @classmethod
    def of_finite(cls, theta: FloatArray, theta_dot: FloatArray, theta_ddot: FloatArray) -> Reference:
        """A reference from arrays already known finite and of one size (a trajectory's
        samples: the checks cost ~20 µs, more than a law's step)."""
        out = object.__new__(cls)
        object.__setattr__(out, "theta", theta)
        object.__setattr__(out, "theta_dot", theta_dot)
        object.__setattr__(out, "theta_ddot", theta_ddot)
        return out

    @classmethod
    def setpoint(cls, theta: FloatArray) -> Reference:
        """A constant set-point: zero rate and acceleration."""
        theta = np.asarray(theta, dtype=float)
        return cls(theta, np.zeros_like(theta), np.zeros_like(theta))


@dataclass(frozen=True)
class Sample:
    """What a controller knows at time ``t`` [s].

    Attributes:
        theta, theta_dot: joint angles [rad] and rates [rad/s], ``(n,)``.
        q, qd: the full generalised state [θ, v] and its rate, ``(N,)``, when the law
            needs ``"state"``; θ and θ̇ are then q[:n], q̇[:n].
        strain: curvature w″ [1/m] at one gauge per link, ``(n,)``, when it needs ``"strain"``;
            ``strain_rate`` its rate [1/(m·s)].
    """

    t: float
    theta: FloatArray
    theta_dot: FloatArray
    q: FloatArray | None = None
    qd: FloatArray | None = None
    strain: FloatArray | None = None
    strain_rate: FloatArray | None = None

    @classmethod
    def from_state(cls, t: float, q: FloatArray, qd: FloatArray, n: int) -> Sample:
        return cls(t, np.asarray(q[:n]), np.asarray(qd[:n]), q=np.asarray(q), qd=np.asarray(qd))

    @classmethod
    def from_inputs(cls, t: float, inputs: Mapping[str, Any], n: int) -> Sample:
        """The sample of joined inputs by kind (:data:`INPUTS`), each with ``position`` and
        ``velocity`` arrays: the full state (``"state"``: q, q̇ in the coordinate order)
        or the joints (``"joints"``: θ, θ̇), and the strain (``"strain"``: w″ per gauge)."""
        strain = inputs["strain"].position if "strain" in inputs else None
        rate = inputs["strain"].velocity if "strain" in inputs else None
        if "state" in inputs:
            q, qd = inputs["state"].position, inputs["state"].velocity
            return cls(t, q[:n], qd[:n], q=q, qd=qd, strain=strain, strain_rate=rate)
        joints = inputs["joints"]
        return cls(t, joints.position, joints.velocity, strain=strain, strain_rate=rate)


@dataclass(frozen=True)
class ControlOutput:
    """Joint torques τ [N·m] ``(n,)`` and the law's internal terms by name (for diagnostics)."""

    tau: FloatArray
    terms: Mapping[str, FloatArray] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """A control law: ``compute`` once per sample, ``reset`` on activation."""

    inputs: frozenset[str]

    def reset(self) -> None: ...

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput: ...
