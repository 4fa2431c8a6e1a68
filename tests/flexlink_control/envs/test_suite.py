"""flexlink_control.envs.suite: the environment through the suite's simulator node over
ROS 2 gives the pure environment's transitions, bit for bit."""

from __future__ import annotations

import time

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


def test_a_pause_between_episodes_changes_nothing():
    """The simulator re-sends an unanswered state after lockstep_resend_s (1 s by
    default): the last episode's last state, re-sent, once reached the next episode's
    wait for that stamp. The env's simulator re-sends nothing (in one process, over
    reliable keep-all, nothing is lost), so a pause longer than that between episodes
    leaves the next one the pure env's."""
    kwargs = {"target": [0.2, 0.1], "max_effort": 1.0, "episode_s": 0.02, "initial_noise": 0.05}
    pure = FlexArm("deluca", **kwargs)
    suite = SuiteFlexArm("deluca", domain_id=fresh_domain_id(), **kwargs)
    try:
        suite.reset(seed=1)
        for _ in range(20):
            suite.step(np.array([0.5, -0.5]))
        stepping = suite._arm.sim_node.lockstep_stepping
        assert stepping.resend_after == 0.0
        until = time.monotonic() + 1.5  # the pause: past the default re-send period
        while time.monotonic() < until:
            suite.spinner.spin_once(0.05)
        assert stepping.resends == 0
        obs_s, _ = suite.reset(seed=2)  # another start: the same stamps, other states
        obs_p, _ = pure.reset(seed=2)
        assert np.array_equal(obs_s, obs_p)
        for _ in range(20):
            got_s, got_p = suite.step(np.array([0.5, -0.5])), pure.step(np.array([0.5, -0.5]))
            assert np.array_equal(got_s[0], got_p[0])
    finally:
        suite.close()


def test_noise_is_the_simulator_nodes_to_give():
    with pytest.raises(EnvConfigError, match="noise_position"):
        SuiteFlexArm("deluca", noise_position=1e-3)
