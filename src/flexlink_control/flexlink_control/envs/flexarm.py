"""``FlexArm``: one flexible arm as a Gymnasium environment (pure: no ROS import).

One env step is one control period ``dt``: the torque is held over it and the arm is
integrated by the simulator's own core (:class:`flexlink_sim.simulation.simulator.Simulator`,
its compiled RK4), so the physics is the suite's. The observation and the action are
those of :mod:`flexlink_control.envs.arm`, the reward and the tasks those of
:mod:`flexlink_control.envs.task`.

An episode is **terminated** when the arm leaves the small-deflection model (a link's
tip slope or deflection ratio beyond the :class:`~flexlink_sim.model.validity.ValidityBound`)
or the integration diverges; ``info["reason"]`` says which. It is **truncated** after
``episode_s`` of simulated time.

Seeding is Gymnasium's: ``reset(seed=...)`` seeds ``self.np_random``; the target, the
initial perturbation, the measurement noise and the seed of the disturbance's noise are
drawn from it. The same seed and actions give the same observations to the bit.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from flexlink_control.envs.arm import ArmSetup, EnvConfigError, arm_setup, episode_steps
from flexlink_control.envs.task import RewardWeights, Task, make_task
from flexlink_sim.compiled.dynamics import attach
from flexlink_sim.model.validity import ValidityBound
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

__all__ = ["FlexArm", "SteppedArm", "render_arm"]

FloatArray = NDArray[np.float64]


class SteppedArm(Protocol):
    """What an episode steps: the simulator core, or the suite's simulator node
    (:class:`flexlink_control.envs.suite.SuiteFlexArm`)."""

    x: FloatArray
    applied_effort: FloatArray
    diverged: str | None

    def step(self, tau_command: FloatArray) -> bool: ...


class FlexArm(gym.Env[FloatArray, FloatArray]):
    """A flexible arm asked to reach a target (see the module docstring).

    Args:
        robot: a preset name or a robot file.
        task: ``set_point`` or ``rest_to_rest`` (:mod:`flexlink_control.envs.task`).
        weights: reward weights over the task's defaults (a mapping or RewardWeights).
        target: θ_d [rad] ``(n,)``; default drawn at each reset within ``±target_range``.
        target_range: [rad].
        dt: the control period [s].
        episode_s: the time limit [s] (truncation).
        max_effort: the action bound [N·m]; default the robot's actuator limit.
        gauges, observe_modes, noise_position, noise_velocity, noise_strain, validity:
            :func:`flexlink_control.envs.arm.arm_setup`.
        initial_noise: standard deviation [rad] of the joint angles at reset (0: at rest
            at zero).
        disturbance: joint torque disturbance of the simulator
            (:class:`~flexlink_sim.simulation.simulator.Disturbance`); default none.
        compiled: step with the compiled kernel (default) or with numpy.
        render_mode: None or ``rgb_array`` (the deformed arm, the target arm in grey).

    Raises:
        EnvConfigError, TaskError: an argument out of its range."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012  (Gymnasium's)

    def __init__(
        self,
        robot: str | Path = "deluca",
        task: str = "set_point",
        weights: RewardWeights | dict[str, float] | None = None,
        target: list[float] | None = None,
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
        disturbance: Disturbance | None = None,
        compiled: bool = True,
        render_mode: str | None = None,
    ) -> None:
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
        self.task: Task = make_task(task, weights, target, target_range)
        self.task.check_links(self.arm.model.n_links)
        self.max_steps = episode_steps(episode_s, dt, initial_noise)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        n = self.arm.model.n_links
        self.robot = robot
        self.disturbance = disturbance or Disturbance.none(n)
        self.disturbance.validate(n)
        self.initial_noise = float(initial_noise)
        self.render_mode = render_mode
        self.compiled = compiled
        if compiled:
            attach(self.arm.model, "rk4")
        limit = self.arm.max_effort
        self.action_space = gym.spaces.Box(-limit, limit, dtype=np.float64)
        size = self.arm.layout.size
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), dtype=np.float64)
        self.sim: SteppedArm | None = None
        self.target = np.zeros(n)
        self.steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        n, N = self.arm.model.n_links, self.arm.model.n_coordinates
        self.target = self.task.draw_target(rng, (n,))
        x0 = np.zeros(2 * N)
        if self.initial_noise > 0.0:
            x0[:n] = self.initial_noise * rng.standard_normal(n)
        self.sim = self._start_arm(x0, int(rng.integers(2**63 - 1)))
        self.steps = 0
        return self._observe(), self._info(None)

    def _start_arm(self, x0: FloatArray, seed: int) -> SteppedArm:
        """The arm of a new episode from state ``x0`` ``(2N,)``, its disturbance noise
        seeded with ``seed``: the simulator core (the suite's form starts its node)."""
        n = self.arm.model.n_links
        config = SimConfig(
            dt=self.arm.dt,
            x0=x0,
            max_effort=self.arm.max_effort,
            gauges=self.arm.gauges,
            disturbance=self.disturbance,
            noise=MeasurementNoise.none(n, len(self.arm.gauges)),
            seed=seed,
            validity=None,  # the episode ends at the bound (step), it is not watched
        )
        return Simulator(self.arm.model, config, compiled=self.compiled)

    def step(self, action: FloatArray) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        if self.sim is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        tau = np.asarray(action, dtype=float)
        if tau.shape != self.action_space.shape or not np.all(np.isfinite(tau)):
            raise ValueError(f"action must be {self.arm.model.n_links} finite torques [N m], got {action!r}")
        ok = self.sim.step(tau)
        self.steps += 1
        idx = self.arm.model.index
        q, qd = self.sim.x[idx.q], self.sim.x[idx.qd]
        slopes, ratios = self.arm.deflection(q)
        reward = self.task.reward(
            self.arm.dt,
            q[idx.theta] - self.target,
            qd[idx.theta],
            ratios / self.arm.validity.max_deflection_ratio,
            self.sim.applied_effort / self.arm.max_effort,
        )
        reason = None if ok else f"diverged: {self.sim.diverged}"
        if reason is None:
            reason = self._outside(slopes, ratios)
        truncated = reason is None and self.steps >= self.max_steps
        if reason is not None:
            reward = reward - self.task.termination_cost(max(self.max_steps - self.steps, 0) * self.arm.dt)
        return self._observe(), float(reward), reason is not None, truncated, self._info(reason, ratios)

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        idx = self.arm.model.index
        return render_arm(self.arm, self.sim.x[idx.q], self.target)

    # -- parts ---------------------------------------------------------------------------
    def _observe(self) -> FloatArray:
        assert self.sim is not None
        idx = self.arm.model.index
        return self.arm.observe(self.sim.x[idx.q], self.sim.x[idx.qd], self.target, self.np_random)

    def _outside(self, slopes: FloatArray, ratios: FloatArray) -> str | None:
        bound = self.arm.validity
        if np.any(slopes > bound.max_tip_slope) or np.any(ratios > bound.max_deflection_ratio):
            return f"left the small-deflection model ({bound.text()})"
        return None

    def _info(self, reason: str | None, ratios: FloatArray | None = None) -> dict[str, Any]:
        assert self.sim is not None
        idx = self.arm.model.index
        q, qd = self.sim.x[idx.q], self.sim.x[idx.qd]
        if ratios is None:
            ratios = self.arm.deflection_ratios(q)
        info: dict[str, Any] = {
            "time_s": self.steps * self.arm.dt,
            "target": self.target.copy(),
            "applied_effort": self.sim.applied_effort.copy(),
            "at_rest": bool(self.task.at_rest(q[idx.theta] - self.target, qd[idx.theta], ratios)),
        }
        if reason is not None:
            info["reason"] = reason
        return info


def render_arm(arm: ArmSetup, q: FloatArray, target: FloatArray, size: int = 256) -> NDArray[np.uint8]:
    """An RGB image ``(size, size, 3)`` of the deformed arm (blue) over the rigid arm at
    the target (grey), the base at the centre, scaled to the arm's reach."""
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    kin = arm.model.kinematics
    reach = float(sum(kin.lengths)) * 1.05
    scale = (size / 2 - 2) / reach

    def draw(points: FloatArray, colour: tuple[int, int, int]) -> None:
        for a, b in itertools.pairwise(points):
            steps = max(2, int(np.hypot(*(b - a)) * scale * 2))
            line = a + np.linspace(0.0, 1.0, steps)[:, None] * (b - a)
            px = np.clip((size / 2 + line[:, 0] * scale).astype(int), 0, size - 1)
            py = np.clip((size / 2 - line[:, 1] * scale).astype(int), 0, size - 1)
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    image[np.clip(py + dy, 0, size - 1), np.clip(px + dx, 0, size - 1)] = colour

    rigid = np.zeros(arm.model.n_coordinates)
    rigid[: arm.model.n_links] = target
    draw(kin.link_points(rigid, 2), (170, 170, 170))
    draw(kin.link_points(q, 20), (31, 119, 180))
    return image
