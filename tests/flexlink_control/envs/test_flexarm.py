"""flexlink_control.envs.flexarm: Gymnasium's checker, determinism, the suite's physics,
the reward's formula, termination and truncation, and bad arguments."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexlink_control.envs as envs
from flexlink_control.envs import EnvConfigError, FlexArm, TaskError
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

pytestmark = pytest.mark.unit

NOISY = {"noise_position": 1e-3, "noise_velocity": 1e-2, "noise_strain": 1e-2, "initial_noise": 0.05}


@pytest.mark.parametrize("robot", ["deluca", "single"])
@pytest.mark.parametrize("task", ["set_point", "rest_to_rest"])
def test_gymnasiums_checker_passes(robot, task):
    env = FlexArm(robot, task, max_effort=2.0, observe_modes=True, render_mode="rgb_array", **NOISY)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # its advice on unbounded, unnormalised Boxes
        check_env(env, skip_render_check=False)


def test_the_registered_id_makes_the_env_and_its_vector_form():
    env = gym.make(envs.ENV_ID, robot="single", max_effort=1.0)
    assert isinstance(env.unwrapped, FlexArm)
    vec = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", robot="single")
    assert isinstance(vec.unwrapped, envs.FlexArmVector)
    assert vec.observation_space.shape == (3, env.observation_space.shape[0])


def _rollout(env: FlexArm, seed: int, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    seen, rewards = [obs], []
    for a in actions:
        obs, r, *_ = env.step(a)
        seen.append(obs)
        rewards.append(r)
    return np.array(seen), np.array(rewards)


def test_the_same_seed_and_actions_give_the_same_observations_to_the_bit():
    actions = np.random.default_rng(7).uniform(-1.0, 1.0, (300, 2))
    disturbance = Disturbance(np.zeros(2), np.full(2, 0.2), np.ones(2), np.zeros(2), np.full(2, 0.05))
    a, b = (FlexArm(max_effort=1.0, disturbance=disturbance, **NOISY) for _ in range(2))
    obs_a, rew_a = _rollout(a, 11, actions)
    obs_b, rew_b = _rollout(b, 11, actions)
    assert np.array_equal(obs_a, obs_b)
    assert np.array_equal(rew_a, rew_b)
    again, _ = _rollout(a, 11, actions)  # the same env, reset with the seed again
    assert np.array_equal(again, obs_a)
    other, _ = _rollout(b, 12, actions)
    assert not np.array_equal(other, obs_a)  # another seed: another target and noise


def test_a_step_is_the_simulators_step_to_the_bit():
    """Without noise the env's arm is the suite's simulator core stepped with the same
    torques: the same states, bit for bit."""
    env = FlexArm("deluca", target=[0.4, -0.2], max_effort=1.5, observe_modes=True)
    env.reset(seed=0)
    n, N = 2, env.arm.model.n_coordinates
    config = SimConfig(
        dt=1e-3,
        x0=np.zeros(2 * N),
        max_effort=np.full(n, 1.5),
        gauges=env.arm.gauges,
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise.none(n, len(env.arm.gauges)),
        validity=None,
    )
    sim = Simulator(env.arm.model, config)
    layout = env.arm.layout
    for k in range(200):
        tau = np.array([2.0 * np.sin(0.02 * k), -1.0])  # beyond the bound at first: saturated alike
        obs, *_ = env.step(tau)
        sim.step(tau)
        q, qd = sim.x[:N], sim.x[N:]
        assert np.array_equal(obs[layout.theta], q[:n])
        assert np.array_equal(obs[layout.theta_dot], qd[:n])
        assert np.array_equal(obs[layout.strain], sim.strain_matrix @ q)
        assert np.array_equal(obs[layout.modal], np.concatenate([q[n:], qd[n:]]))
        assert np.array_equal(obs[layout.target], [0.4, -0.2])


def test_the_reward_is_the_documented_weighted_cost():
    env = FlexArm("deluca", "rest_to_rest", target=[0.3, 0.1], max_effort=2.0)
    env.reset(seed=0)
    tau = np.array([1.0, -0.5])
    _, reward, *_ = env.step(tau)
    idx, N = env.arm.model.index, env.arm.model.n_coordinates
    q, qd = env.sim.x[:N], env.sim.x[N:]
    slope_ratio = env.arm.deflection_ratios(q) / 0.1  # the default bound on w/L
    w = envs.TASKS["rest_to_rest"]
    cost = (
        w.tracking * np.sum((q[idx.theta] - [0.3, 0.1]) ** 2)
        + w.rate * np.sum(qd[idx.theta] ** 2)
        + w.vibration * np.sum(slope_ratio**2)
        + w.torque * np.sum((tau / 2.0) ** 2)
    )
    assert reward == pytest.approx(-1e-3 * cost, rel=1e-12)
    assert env.task.weights == w


def test_leaving_the_small_deflection_model_terminates_with_the_reason_and_its_cost():
    env = FlexArm("single", target=[0.0], max_effort=100.0, episode_s=5.0)
    env.reset(seed=0)
    for k in range(5000):
        _, reward, terminated, truncated, info = env.step(np.array([100.0 if (k // 20) % 2 == 0 else -100.0]))
        if terminated or truncated:
            break
    assert terminated
    assert not truncated
    assert "left the small-deflection model" in info["reason"]
    assert info["time_s"] < 5.0
    # the terminating step also costs w_termination (10 /s) per second not completed
    assert reward <= -10.0 * (5.0 - info["time_s"]) + 1e-9


def test_the_time_limit_truncates_the_episode():
    env = FlexArm("deluca", episode_s=0.05, max_effort=1.0)
    env.reset(seed=1)
    flags = [env.step(np.zeros(2))[3] for _ in range(50)]
    assert flags == [False] * 49 + [True]


def test_a_bad_action_is_refused_and_not_applied():
    env = FlexArm(max_effort=1.0)
    env.reset(seed=0)
    before = env.sim.x.copy()
    for bad in ([np.nan, 0.0], [0.0], [[0.0, 0.0]]):
        with pytest.raises(ValueError, match="finite torques"):
            env.step(np.array(bad))
    assert np.array_equal(env.sim.x, before)
    with pytest.raises(gym.error.ResetNeeded):
        FlexArm(max_effort=1.0).step(np.zeros(2))


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"robot": "no_such_arm"}, EnvConfigError, "robot no_such_arm"),
        ({"dt": 0.0}, EnvConfigError, "dt must be"),
        ({"max_effort": -1.0}, EnvConfigError, "max_effort must be"),
        ({"max_effort": 1e6}, EnvConfigError, "actuator_limit"),
        ({"gauges": [(5, 0.0)]}, EnvConfigError, "gauges"),
        ({"noise_strain": -1.0}, EnvConfigError, "noise_strain"),
        ({"episode_s": 0.0}, EnvConfigError, "episode_s"),
        ({"initial_noise": np.inf}, EnvConfigError, "initial_noise"),
        ({"render_mode": "human"}, EnvConfigError, "render_mode"),
        ({"task": "juggle"}, TaskError, "unknown task 'juggle'"),
        ({"weights": {"speed": 1.0}}, TaskError, "unknown reward weight"),
        ({"weights": {"torque": -1.0}}, TaskError, "torque must be"),
        ({"target": [0.1]}, TaskError, "the arm has 2 joints"),
        ({"target_range": -1.0}, TaskError, "target_range"),
    ],
)
def test_bad_arguments_are_one_clear_error(kwargs, error, message):
    with pytest.raises(error, match=message):
        FlexArm(**kwargs)


def test_render_draws_the_arm_and_the_target():
    env = FlexArm("deluca", target=[1.0, 0.5], max_effort=1.0, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (256, 256, 3)
    assert image.dtype == np.uint8
    blue = np.all(image == (31, 119, 180), axis=-1)
    grey = np.all(image == (170, 170, 170), axis=-1)
    assert blue.sum() > 100
    assert grey.sum() > 100
    assert FlexArm(max_effort=1.0).render() is None  # no render mode


def test_at_rest_says_the_arm_is_still_at_its_target():
    env = FlexArm("deluca", "rest_to_rest", target=[0.0, 0.0], max_effort=1.0)
    _, info = env.reset(seed=0)
    assert info["at_rest"]  # at rest at zero, the target
    for _ in range(50):  # 1 N m for 50 ms: θ̇₁ ≈ 0.5 rad/s, beyond the 0.1 rad/s of rest
        *_, info = env.step(np.array([1.0, 0.0]))
    assert not info["at_rest"]
