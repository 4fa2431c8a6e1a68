"""What the arm is asked to do, and the reward for it (pure numpy, one arm or a batch).

The reward of one control period of length ``dt`` is a weighted cost, times ``dt`` so
that an episode's return is (minus) the integral of the cost over its time, whatever
the rate::

    r = −dt · ( w_tracking · Σ_i (θ_i − θ_d,i)²              [rad²]
              + w_rate     · Σ_i θ̇_i²                        [(rad/s)²]
              + w_vibration · Σ_i (w_i(L_i) / L_i / ρ_max)²   [-]
              + w_torque   · Σ_i (τ_i / τ_max,i)² )           [-]

``w_i(L_i) / L_i`` is link i's tip deflection over its length, and ``ρ_max`` the
small-deflection bound on it (:class:`flexlink_sim.model.validity.ValidityBound`, 0.1 by
default), so 1 is the edge of the model. ``τ_max`` is the action's bound.

The step that terminates an episode (the arm left the model, or diverged) also costs
``w_termination`` [1/s] for every second of the episode it did not complete. Without it,
a cost that is always ≥ 0 makes ending early pay: the first random search on this
reward learned, in five iterations, to throw the arm out of the model in 21 ms.

Two tasks share the observation and the physics and differ in their weights:

* ``set_point``: reach θ_d and track it (w_tracking 1, w_rate 0, w_vibration 0.1,
  w_torque 1e-3, w_termination 10);
* ``rest_to_rest``: reach θ_d and be still there, the arm's joints and its links
  (w_tracking 1, w_rate 0.05, w_vibration 1, w_torque 1e-3, w_termination 10).

``info["at_rest"]`` says when the arm is within :attr:`Task.rest_tolerance` of θ_d on
every joint [rad], its joint rates below ten times that [rad/s] and every tip
deflection ratio below it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConfigurationError

__all__ = ["TASKS", "RewardWeights", "Task", "TaskError", "make_task", "task"]

FloatArray = NDArray[np.float64]


class TaskError(ConfigurationError):
    """A task or a weight that is not one (unknown name, negative or non-finite weight)."""


@dataclass(frozen=True)
class RewardWeights:
    """The weights of the cost terms (module docstring); each finite and ≥ 0."""

    tracking: float = 1.0
    rate: float = 0.0
    vibration: float = 0.1
    torque: float = 1e-3
    termination: float = 10.0

    def __post_init__(self) -> None:
        for name in ("tracking", "rate", "vibration", "torque", "termination"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0.0):
                raise TaskError(f"reward weight {name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class Task:
    """A task: its name, the weights, and the rest tolerance [rad] of ``info["at_rest"]``.

    The target θ_d is ``target`` [rad] if given (``(n,)``), else drawn at each reset,
    uniform within ``±target_range`` [rad] of zero on every joint, from the env's
    generator."""

    name: str
    weights: RewardWeights = field(default_factory=RewardWeights)
    target: tuple[float, ...] | None = None
    target_range: float = 1.0
    rest_tolerance: float = 0.01

    def __post_init__(self) -> None:
        if self.name not in TASKS:
            raise TaskError(f"unknown task {self.name!r} (tasks: {', '.join(TASKS)})")
        if not (np.isfinite(self.target_range) and self.target_range >= 0.0):
            raise TaskError(f"target_range must be a finite number >= 0 [rad], got {self.target_range!r}")
        if not (np.isfinite(self.rest_tolerance) and self.rest_tolerance > 0.0):
            raise TaskError(f"rest_tolerance must be a finite number > 0 [rad], got {self.rest_tolerance!r}")
        if self.target is not None and not np.all(np.isfinite(self.target)):
            raise TaskError(f"target must be finite [rad], got {self.target!r}")

    def check_links(self, n: int) -> None:
        """Raises TaskError if a given target is not one angle per joint of an n-link arm."""
        if self.target is not None and len(self.target) != n:
            raise TaskError(f"target has {len(self.target)} angles; the arm has {n} joints")

    def draw_target(self, rng: np.random.Generator, shape: tuple[int, ...]) -> FloatArray:
        """θ_d of shape ``shape`` (``(n,)`` or ``(n, B)``): the given target, or drawn."""
        if self.target is not None:
            target = np.asarray(self.target, dtype=float)
            return np.array(np.broadcast_to(target.reshape(-1, *([1] * (len(shape) - 1))), shape))
        return rng.uniform(-self.target_range, self.target_range, shape)

    def reward(
        self,
        dt: float,
        error: FloatArray,
        rate: FloatArray,
        deflection: FloatArray,
        torque: FloatArray,
    ) -> FloatArray:
        """The reward of one period: ``error`` θ − θ_d [rad], ``rate`` θ̇ [rad/s],
        ``deflection`` tip deflection ratio over its bound [-], ``torque`` τ / τ_max [-],
        each ``(n,)`` or ``(n, B)``; a scalar array or ``(B,)``."""
        w = self.weights
        cost = (
            w.tracking * np.sum(error**2, axis=0)
            + w.rate * np.sum(rate**2, axis=0)
            + w.vibration * np.sum(deflection**2, axis=0)
            + w.torque * np.sum(torque**2, axis=0)
        )
        return np.asarray(-dt * cost, dtype=float)

    def termination_cost(self, remaining_s: Any) -> Any:
        """What the terminating step also costs: ``w_termination`` × the episode time
        [s] it did not complete (a scalar or ``(B,)``)."""
        return self.weights.termination * np.asarray(remaining_s, dtype=float)

    def at_rest(self, error: FloatArray, rate: FloatArray, deflection_ratio: FloatArray) -> Any:
        """Within the rest tolerance (module docstring): a bool or ``(B,)`` bools."""
        tol = self.rest_tolerance
        return (
            np.all(np.abs(error) <= tol, axis=0)
            & np.all(np.abs(rate) <= 10.0 * tol, axis=0)
            & np.all(np.abs(deflection_ratio) <= tol, axis=0)
        )


#: the tasks' default weights (module docstring)
TASKS: dict[str, RewardWeights] = {
    "set_point": RewardWeights(tracking=1.0, rate=0.0, vibration=0.1, torque=1e-3, termination=10.0),
    "rest_to_rest": RewardWeights(tracking=1.0, rate=0.05, vibration=1.0, torque=1e-3, termination=10.0),
}


def task(name: str, weights: RewardWeights | dict[str, float] | None = None, **options: Any) -> Task:
    """The task ``name`` with its default weights, those in ``weights`` put over them.

    Raises:
        TaskError: an unknown task, weight or option, or a bad value."""
    if name not in TASKS:
        raise TaskError(f"unknown task {name!r} (tasks: {', '.join(TASKS)})")
    base = TASKS[name]
    if isinstance(weights, RewardWeights):
        base = weights
    elif weights is not None:
        known = {"tracking", "rate", "vibration", "torque", "termination"}
        unknown = set(weights) - known
        if unknown:
            raise TaskError(f"unknown reward weight(s) {sorted(unknown)} ({', '.join(sorted(known))})")
        base = replace(base, **weights)
    try:
        return Task(name, base, **options)
    except TypeError as exc:
        raise TaskError(f"task {name}: {exc}") from None


def make_task(
    name: str,
    weights: RewardWeights | dict[str, float] | None,
    target: list[float] | tuple[float, ...] | None,
    target_range: float,
) -> Task:
    """:func:`task` from an environment's arguments (``target`` a list of angles or None)."""
    fixed = None if target is None else tuple(float(t) for t in target)
    return task(name, weights, target=fixed, target_range=target_range)
