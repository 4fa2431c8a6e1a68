"""``FlexArmVector``: N flexible arms stepped together on the batched core, as a
Gymnasium ``VectorEnv`` (pure: no ROS import).

The arms are an :class:`~flexlink_sim.simulation.population.ArmPopulation`: one compiled
RK4 step of all of them per env step, the arms on the last axis. Observation, action,
reward, tasks, termination and truncation are :class:`~flexlink_control.envs.flexarm.FlexArm`'s,
per arm. With ``spread > 0`` every arm has its own stiffness, modal damping (each link's
EI and ζ times a factor uniform in ``1 ± spread``) and payload mass (the same, for the
assumed-modes models), drawn once from ``parameter_seed``, the Monte Carlo study's way
(:mod:`flexlink_control.studies.montecarlo`): domain randomisation over the arms, each
arm keeping its parameters from episode to episode.

Autoreset is Gymnasium's ``NEXT_STEP`` mode: the step after an arm's episode ended
returns that arm's first observation of its next episode, with reward 0 and neither
flag set, and ignores its action.

Seeding: ``reset(seed=...)`` seeds the env's generator; targets, initial perturbations
and measurement noise of every arm are drawn from it, so the same seed and actions
give the same observations to the bit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from flexlink_control.envs.arm import ArmSetup, EnvConfigError, arm_setup, episode_steps
from flexlink_control.envs.task import RewardWeights, Task, make_task
from flexlink_sim.model.dynamics import AssumedModesModel
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.validity import ValidityBound
from flexlink_sim.simulation.population import ArmPopulation
from flexlink_sim.simulation.simulator import diverged

__all__ = ["FlexArmVector"]

FloatArray = NDArray[np.float64]

#: the simulator's bounds on a state (SimConfig's defaults)
_MAX_ABS_COORDINATE = 1e3
_MAX_ABS_RATE = 1e4


class FlexArmVector(gym.vector.VectorEnv[FloatArray, FloatArray, NDArray[Any]]):
    """N arms (see the module docstring). Arguments as :class:`FlexArm`'s, and:

    Args:
        target: θ_d [rad]: ``(n,)`` for every arm, or ``(num_envs, n)``, each arm its own;
            default drawn at each reset.
        num_envs: N, the number of arms (≥ 1).
        spread: the parameter spread (0: every arm the nominal one), in [0, 0.9].
        parameter_seed: the seed of the parameter draw.
        compiled: step with the compiled kernel (default) or with numpy.

    Raises:
        EnvConfigError, TaskError: an argument out of its range."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012  (Gymnasium's)

    def __init__(
        self,
        num_envs: int,
        robot: str | Path = "deluca",
        task: str = "set_point",
        weights: RewardWeights | dict[str, float] | None = None,
        target: list[float] | list[list[float]] | None = None,
        target_range: float = 1.0,
        dt: float = 1e-3,
        episode_s: float = 2.0,
        max_effort: float | list[float] | None = None,
        gauges: list[tuple[int, float]] | None = None,
        observe_modes: bool = False,
        noise_position: float = 0.0,
        noise_velocity: float = 0.0,
        noise_strain: float = 0.0,
        validity: ValidityBound | None = None,
        initial_noise: float = 0.0,
        spread: float = 0.0,
        parameter_seed: int = 0,
        compiled: bool = True,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise EnvConfigError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if not (np.isfinite(spread) and 0.0 <= spread <= 0.9):
            raise EnvConfigError(f"spread must be in [0, 0.9], got {spread!r}")
        self.arm: ArmSetup = arm_setup(
            robot,
            dt,
            max_effort,
            gauges,
            observe_modes,
            noise_position,
            noise_velocity,
            noise_strain,
            validity,
        )
        model = self.arm.model
        n, N, B = model.n_links, model.n_coordinates, num_envs
        #: each arm's own fixed target ``(n, B)``, when ``target`` gave one per arm
        self.arm_targets: FloatArray | None = None
        if target is not None and np.ndim(target) == 2:
            given = np.asarray(target, dtype=float)
            if given.shape != (B, n) or not np.all(np.isfinite(given)):
                raise EnvConfigError(
                    f"a target per arm must be ({B}, {n}) finite angles [rad], got {given.shape}"
                )
            self.arm_targets = np.ascontiguousarray(given.T)
            target = None
        self.task: Task = make_task(task, weights, target, target_range)  # type: ignore[arg-type]
        self.task.check_links(n)
        self.num_envs = B
        self.max_steps = episode_steps(episode_s, dt, initial_noise)
        self.initial_noise = float(initial_noise)
        draw = np.random.default_rng(parameter_seed)
        k = d = payload = None
        if spread > 0.0:
            k = draw.uniform(1.0 - spread, 1.0 + spread, (n, B))
            d = draw.uniform(1.0 - spread, 1.0 + spread, (n, B))
            if isinstance(model, AssumedModesModel):
                payload = model.params.payload_mass * draw.uniform(1.0 - spread, 1.0 + spread, B)
        self.population = ArmPopulation(model, B, k, d, payload, compiled=compiled)
        limit = self.arm.max_effort
        self.single_action_space = gym.spaces.Box(-limit, limit, dtype=np.float64)
        self.single_observation_space = gym.spaces.Box(
            -np.inf, np.inf, (self.arm.layout.size,), dtype=np.float64
        )
        self.action_space = batch_space(self.single_action_space, B)
        self.observation_space = batch_space(self.single_observation_space, B)
        self.x = np.zeros((2 * N, B))
        self.target = np.zeros((n, B))
        self.steps = np.zeros(B, dtype=np.int64)
        self.applied = np.zeros((n, B))
        self._autoreset = np.zeros(B, dtype=bool)
        self._reset_done = False

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        if isinstance(seed, list):
            raise EnvConfigError("seed one generator for all arms: an int or None, not a list")
        super().reset(seed=seed)
        everyone = np.ones(self.num_envs, dtype=bool)
        self._start(everyone)
        self._autoreset[:] = False
        self._reset_done = True
        idx = self.arm.model.index
        return self.arm.observe(self.x[idx.q], self.x[idx.qd], self.target, self.np_random), self._infos(None)

    def step(
        self, actions: FloatArray
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._reset_done:
            raise gym.error.ResetNeeded("call reset() before step()")
        n, B = self.arm.model.n_links, self.num_envs
        tau = np.asarray(actions, dtype=float)
        if tau.shape != (B, n) or not np.all(np.isfinite(tau)):
            raise ValueError(f"actions must be ({B}, {n}) finite torques [N m], got shape {tau.shape}")
        limit = self.arm.max_effort[:, None]
        u = np.clip(tau.T, -limit, limit)
        x, failed = self._integrate(u)
        idx = self.arm.model.index
        bad = failed | diverged(x, idx, _MAX_ABS_COORDINATE, _MAX_ABS_RATE)
        self.x = np.where(bad[None, :], self.x, x)  # a diverged arm keeps its last state
        self.applied = u
        self.steps += 1
        q, qd = self.x[idx.q], self.x[idx.qd]
        slopes, ratios = self.arm.deflection(q)
        bound = self.arm.validity
        outside = np.any(slopes > bound.max_tip_slope, axis=0) | np.any(
            ratios > bound.max_deflection_ratio, axis=0
        )
        rewards = self.task.reward(
            self.arm.dt,
            q[idx.theta] - self.target,
            qd[idx.theta],
            ratios / bound.max_deflection_ratio,
            u / limit,
        )
        terminated = bad | outside
        truncated = ~terminated & (self.steps >= self.max_steps)
        remaining = np.maximum(self.max_steps - self.steps, 0) * self.arm.dt
        rewards = rewards - np.where(terminated, self.task.termination_cost(remaining), 0.0)
        reasons = np.full(B, "", dtype=object)
        reasons[outside] = f"left the small-deflection model ({bound.text()})"
        reasons[failed] = "diverged: inertia matrix M(q) is not positive definite"
        reasons[bad & ~failed] = "diverged: the state left the simulator's bounds"
        # NEXT_STEP autoreset: the arms whose episode ended last step start again now
        again = self._autoreset
        if np.any(again):
            self._start(again)
            rewards[again] = 0.0
            terminated[again] = False
            truncated[again] = False
            reasons[again] = ""
            q, qd = self.x[idx.q], self.x[idx.qd]
            ratios = self.arm.deflection_ratios(q)
        self._autoreset = terminated | truncated
        obs = self.arm.observe(q, qd, self.target, self.np_random)
        return obs, rewards, terminated, truncated, self._infos(reasons, ratios)

    # -- parts ---------------------------------------------------------------------------
    def _start(self, arms: NDArray[np.bool_]) -> None:
        """New episodes for ``arms``: target, state at rest (perturbed), time 0."""
        n, N = self.arm.model.n_links, self.arm.model.n_coordinates
        count = int(arms.sum())
        rng = self.np_random
        if self.arm_targets is not None:
            self.target[:, arms] = self.arm_targets[:, arms]
        else:
            self.target[:, arms] = self.task.draw_target(rng, (n, count))
        x0 = np.zeros((2 * N, count))
        if self.initial_noise > 0.0:
            x0[:n] = self.initial_noise * rng.standard_normal((n, count))
        self.x[:, arms] = x0
        self.steps[arms] = 0
        self.applied[:, arms] = 0.0

    def _integrate(self, u: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """One RK4 step of every arm; (new states, which arms' M(q) was not positive
        definite: those found one by one in numpy when the batch could not be stepped)."""
        failed = np.zeros(self.num_envs, dtype=bool)
        try:
            return self.population.step(0.0, self.x, u, self.arm.dt), failed
        except np.linalg.LinAlgError:
            out = self.x.copy()
            pop = self.population
            for b in range(self.num_envs):
                arm = slice(b, b + 1)
                try:
                    out[:, arm] = rk4_step(
                        pop._derivative, 0.0, self.x[:, arm], self.arm.dt, u[:, arm], arm, None
                    )
                except np.linalg.LinAlgError:
                    failed[b] = True
            return out, failed

    def _infos(self, reasons: NDArray[Any] | None, ratios: FloatArray | None = None) -> dict[str, Any]:
        idx = self.arm.model.index
        q, qd = self.x[idx.q], self.x[idx.qd]
        if ratios is None:
            ratios = self.arm.deflection_ratios(q)
        infos: dict[str, Any] = {
            "time_s": self.steps * self.arm.dt,
            "target": self.target.T.copy(),
            "applied_effort": self.applied.T.copy(),
            "at_rest": np.asarray(self.task.at_rest(q[idx.theta] - self.target, qd[idx.theta], ratios)),
        }
        if reasons is not None:
            infos["reason"] = reasons
        return infos
