"""The arm of an environment: model, period, action bound, gauges, noise, and the layout
of the observation (pure numpy; shared by :class:`~flexlink_control.envs.flexarm.FlexArm`
and :class:`~flexlink_control.envs.vector.FlexArmVector`).

Observation, in this order (:class:`ObservationLayout` names the slices):

=================  ========  =========================================================
part               size      what
=================  ========  =========================================================
``theta``          n         joint angles θ [rad] (the encoders, with their noise)
``theta_dot``      n         joint rates θ̇ [rad/s] (with noise)
``strain``         G         curvature w″ at each gauge [1/m] (with noise); default one
                             gauge at the base of each link
``target``         n         the reference θ_d [rad]
``modes``          M         the true modal coordinates v (``observe_modes=True`` only)
``mode_rates``     M         their rates v̇ [1/s] (``observe_modes=True`` only)
=================  ========  =========================================================

The action is the joint torque τ [N·m], ``(n,)``, in ``[−max_effort, max_effort]``;
the simulator saturates anything beyond (as the suite's simulator does).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.policy import observation_vector
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import effort_beyond_limit, load_preset
from flexlink_sim.model.validity import ValidityBound, deflection_figures

__all__ = ["ArmSetup", "EnvConfigError", "ObservationLayout", "arm_setup", "episode_steps"]

FloatArray = NDArray[np.float64]


class EnvConfigError(ConfigurationError):
    """An environment's arguments do not describe an arm it can run."""


@dataclass(frozen=True)
class ObservationLayout:
    """Named slices of the observation vector (the module docstring's table)."""

    n: int
    gauges: int
    modes: int
    observe_modes: bool

    @property
    def theta(self) -> slice:
        return slice(0, self.n)

    @property
    def theta_dot(self) -> slice:
        return slice(self.n, 2 * self.n)

    @property
    def strain(self) -> slice:
        return slice(2 * self.n, 2 * self.n + self.gauges)

    @property
    def target(self) -> slice:
        start = 2 * self.n + self.gauges
        return slice(start, start + self.n)

    @property
    def modal(self) -> slice:
        """v then v̇ (empty unless ``observe_modes``)."""
        start = 3 * self.n + self.gauges
        return slice(start, start + (2 * self.modes if self.observe_modes else 0))

    @property
    def size(self) -> int:
        return 3 * self.n + self.gauges + (2 * self.modes if self.observe_modes else 0)


@dataclass(frozen=True)
class ArmSetup:
    """An environment's arm (see :func:`arm_setup`)."""

    model: ArmModel
    dt: float
    max_effort: FloatArray
    gauges: tuple[tuple[int, float], ...]
    strain_matrix: FloatArray
    validity: ValidityBound
    noise_position: float
    noise_velocity: float
    noise_strain: float
    layout: ObservationLayout

    def observe(
        self, q: FloatArray, qd: FloatArray, target: FloatArray, rng: np.random.Generator | None
    ) -> FloatArray:
        """The observation of states q, q̇ ``(N,)`` or ``(N, B)`` with target ``(n,)`` or
        ``(n, B)``; noise drawn from ``rng`` (theta, theta_dot, strain, in that order)
        where its standard deviation is not 0: ``(size,)`` or ``(B, size)``."""
        idx, L = self.model.index, self.layout
        theta, theta_dot, strain = q[idx.theta], qd[idx.theta], self.strain_matrix @ q
        if rng is not None:
            if self.noise_position > 0.0:
                theta = theta + self.noise_position * rng.standard_normal(theta.shape)
            if self.noise_velocity > 0.0:
                theta_dot = theta_dot + self.noise_velocity * rng.standard_normal(theta_dot.shape)
            if self.noise_strain > 0.0:
                strain = strain + self.noise_strain * rng.standard_normal(strain.shape)
        modes = (q[idx.v], qd[idx.v]) if L.observe_modes else None  # q̇ has q's layout: v̇ is qd[v]
        obs = observation_vector(theta, theta_dot, strain, target, modes)
        return np.ascontiguousarray(obs.T)

    def deflection(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(|w_i′(L_i)| [rad], |w_i(L_i)| / L_i) of each link, each ``(n,)`` or ``(n, B)``
        for q ``(N,)`` or ``(N, B)``; zeros on the book's model, whose coordinates are
        not deflections."""
        if not self.model.params.physical:
            zeros = np.zeros((self.model.n_links, *q.shape[1:]))
            return zeros, zeros
        slopes, ratios = deflection_figures(self.model.kinematics, q.T)
        return np.asarray(slopes.T), np.asarray(ratios.T)

    def deflection_ratios(self, q: FloatArray) -> FloatArray:
        """|w_i(L_i)| / L_i of each link (:meth:`deflection`)."""
        return self.deflection(q)[1]

    def tip_slopes(self, q: FloatArray) -> FloatArray:
        """|w_i′(L_i)| [rad] of each link (:meth:`deflection`)."""
        return self.deflection(q)[0]


def arm_setup(
    robot: str | Path = "deluca",
    dt: float = 1e-3,
    max_effort: float | list[float] | None = None,
    gauges: list[tuple[int, float]] | None = None,
    observe_modes: bool = False,
    noise_position: float = 0.0,
    noise_velocity: float = 0.0,
    noise_strain: float = 0.0,
    validity: ValidityBound | None = None,
) -> ArmSetup:
    """The arm of a preset's name or a robot file, checked.

    Args:
        robot: a preset (``deluca``, ``single``, ``book``) or a robot file's path.
        dt: the control period [s], one env step; > 0.
        max_effort: the action bound per joint [N·m] (one number for all, or one per
            joint); default the robot's ``actuator_limit``; never beyond it.
        gauges: (link index, abscissa [m]) of each strain gauge; default one at the base
            of each link.
        observe_modes: append the true modal state to the observation.
        noise_position, noise_velocity, noise_strain: measurement noise standard
            deviations [rad, rad/s, 1/m], ≥ 0.
        validity: the small-deflection bound an episode must stay within.

    Raises:
        EnvConfigError: any argument out of its range (the message names it)."""
    try:
        params = load_preset(robot)
    except ConfigurationError as exc:
        raise EnvConfigError(f"robot {robot!s}: {exc}") from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)  # the book's: loaded as published
        model = build_model(params)
    n, N = model.n_links, model.n_coordinates
    if not (isinstance(dt, int | float) and np.isfinite(dt) and dt > 0.0):
        raise EnvConfigError(f"dt must be a number > 0 [s], got {dt!r}")
    limit = np.asarray(params.actuator_limit, dtype=float)
    effort = limit if max_effort is None else np.broadcast_to(np.asarray(max_effort, dtype=float), (n,))
    if effort.shape != (n,) or not np.all(np.isfinite(effort)) or np.any(effort <= 0.0):
        raise EnvConfigError(f"max_effort must be one number > 0 or {n} of them [N m], got {max_effort!r}")
    beyond = effort_beyond_limit(list(effort), params)
    if beyond is not None:
        raise EnvConfigError(beyond)
    try:
        chosen = (
            model.kinematics.default_gauges() if gauges is None else [(int(i), float(x)) for i, x in gauges]
        )
        strain = model.kinematics.strain_matrix(chosen)
    except (ValueError, IndexError, TypeError) as exc:
        raise EnvConfigError(f"gauges {gauges!r}: {exc}") from None
    for name, std in (("noise_position", noise_position), ("noise_velocity", noise_velocity)):
        if not (np.isfinite(std) and std >= 0.0):
            raise EnvConfigError(f"{name} must be a finite number >= 0, got {std!r}")
    if not (np.isfinite(noise_strain) and noise_strain >= 0.0):
        raise EnvConfigError(f"noise_strain must be a finite number >= 0, got {noise_strain!r}")
    layout = ObservationLayout(n, len(chosen), N - n, bool(observe_modes))
    return ArmSetup(
        model=model,
        dt=float(dt),
        max_effort=np.array(effort, dtype=float),
        gauges=tuple((int(i), float(x)) for i, x in chosen),
        strain_matrix=np.asarray(strain, dtype=float),
        validity=validity or ValidityBound(),
        noise_position=float(noise_position),
        noise_velocity=float(noise_velocity),
        noise_strain=float(noise_strain),
        layout=layout,
    )


def episode_steps(episode_s: float, dt: float, initial_noise: float) -> int:
    """The steps of an episode of ``episode_s`` [s] at ``dt``, its start's
    ``initial_noise`` [rad] checked too.

    Raises:
        EnvConfigError: ``episode_s`` is not ≥ dt, or ``initial_noise`` not finite ≥ 0."""
    if not (np.isfinite(episode_s) and episode_s >= dt):
        raise EnvConfigError(f"episode_s must be >= dt ({dt:g} s), got {episode_s!r}")
    if not (np.isfinite(initial_noise) and initial_noise >= 0.0):
        raise EnvConfigError(f"initial_noise must be a finite number >= 0 [rad], got {initial_noise!r}")
    return round(episode_s / dt)
