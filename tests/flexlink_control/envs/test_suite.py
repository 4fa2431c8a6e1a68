"""flexlink_control.envs.suite: the environment through the suite's simulator node over
ROS 2 gives the pure environment's transitions, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from ros_harness import fresh_domain_id

from flexlink_control.envs import EnvConfigError, FlexArm
from flexlink_control.envs.suite import SuiteFlexArm
from flexlink_sim.simulation.simulator import Disturbance

pytestmark = pytest.mark.ros  # the simulator node spun in this process


def test_the_suites_transitions_are_the_pure_envs_to_the_bit():
    """A disturbance with noise, a random start, random torques (beyond the bound at
    times), two episodes: observations, rewards and flags equal, step for step."""
    disturbance = Disturbance(np.full(2, 0.01), np.full(2, 0.05), np.ones(2), np.zeros(2), np.full(2, 0.02))
    kwargs = {
        "target_range": 0.3,
        "max_effort": 1.0,
        "episode_s": 0.15,
        "initial_noise": 0.05,
        "disturbance": disturbance,
        "observe_modes": True,
    }
    pure = FlexArm("deluca", **kwargs)
    suite = SuiteFlexArm("deluca", domain_id=fresh_domain_id(), **kwargs)
    try:
        actions = np.random.default_rng(4).uniform(-1.5, 1.5, (300, 2))
        for episode, seed in enumerate((21, 22)):
            obs_p, _ = pure.reset(seed=seed)
            obs_s, _ = suite.reset(seed=seed)
            assert np.array_equal(obs_s, obs_p), episode
            for k, a in enumerate(actions[: pure.max_steps]):
                got_p, got_s = pure.step(a), suite.step(a)
                assert np.array_equal(got_s[0], got_p[0]), (episode, k)
                assert got_s[1:4] == got_p[1:4], (episode, k)  # reward, terminated, truncated
            assert got_s[3]  # truncated at 0.15 s
    finally:
        suite.close()


def test_noise_is_the_simulator_nodes_to_give():
    with pytest.raises(EnvConfigError, match="noise_position"):
        SuiteFlexArm("deluca", noise_position=1e-3)
