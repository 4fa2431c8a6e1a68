"""flexlink_control.envs.vector: the batched env against the single one, determinism,
Gymnasium's NEXT_STEP autoreset, parameter spread, independence of the arms."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_control.envs import EnvConfigError, FlexArm, FlexArmVector

pytestmark = pytest.mark.unit

TARGET = [0.4, -0.3]


def _torques(steps: int, arms: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, arms, 2))


@pytest.mark.parametrize("compiled", [True, False])
def test_each_arm_of_the_batch_is_the_single_env(compiled):
    """Spread 0, no noise, a fixed target: arm b of the batch follows the single env
    driven with arm b's torques (another kernel: equal to rounding)."""
    actions = _torques(150, 3)
    vec = FlexArmVector(3, target=TARGET, max_effort=1.0, observe_modes=True, compiled=compiled)
    obs_v, _ = vec.reset(seed=0)
    singles = [FlexArm(target=TARGET, max_effort=1.0, observe_modes=True) for _ in range(3)]
    obs_s = np.array([env.reset(seed=0)[0] for env in singles])
    np.testing.assert_array_equal(obs_v, obs_s)
    for a in actions:
        obs_v, rew_v, term_v, trunc_v, _ = vec.step(a)
        steps = [env.step(a[b]) for b, env in enumerate(singles)]
        np.testing.assert_allclose(obs_v, [s[0] for s in steps], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(rew_v, [s[1] for s in steps], rtol=1e-9, atol=1e-15)
        assert list(term_v) == [s[2] for s in steps]
        assert list(trunc_v) == [s[3] for s in steps]


def test_the_same_seed_and_actions_give_the_same_observations_to_the_bit():
    actions = _torques(100, 8)
    runs = []
    for _ in range(2):
        vec = FlexArmVector(
            8, max_effort=1.0, noise_position=1e-3, noise_strain=1e-2, initial_noise=0.05, spread=0.2
        )
        seen = [vec.reset(seed=5)[0]]
        seen += [vec.step(a)[0] for a in actions]
        runs.append(np.array(seen))
    assert np.array_equal(runs[0], runs[1])


def test_next_step_autoreset_starts_the_ended_arm_again():
    vec = FlexArmVector(2, max_effort=1.0, episode_s=0.01)  # 10 steps
    obs, _ = vec.reset(seed=0)
    first_targets = vec.target.copy()
    for _ in range(9):
        _, _, term, trunc, _ = vec.step(np.zeros((2, 2)))
        assert not term.any()
        assert not trunc.any()
    _, _, term, trunc, info = vec.step(np.zeros((2, 2)))
    assert list(trunc) == [True, True]
    assert not term.any()
    assert list(info["time_s"]) == pytest.approx([0.01, 0.01])
    obs, reward, term, trunc, info = vec.step(np.ones((2, 2)))  # the action of the reset step is ignored
    assert list(reward) == [0.0, 0.0]
    assert not (term | trunc).any()
    assert list(info["time_s"]) == [0.0, 0.0]
    assert not np.array_equal(vec.target, first_targets)  # a new target for the new episode
    layout = vec.arm.layout
    assert np.array_equal(obs[:, layout.theta], np.zeros((2, 2)))  # at rest again, untouched
    assert np.array_equal(obs[:, layout.target], vec.target.T)


def test_an_arm_that_ends_leaves_the_others_as_they_were():
    """Arm 0 driven out of the model (terminated, then reset) while arm 1 tracks: arm 1's
    observations are those of a batch where arm 0 did nothing."""
    wild, calm = np.zeros((400, 2, 2)), np.zeros((400, 2, 2))
    wild[:, 0] = np.where((np.arange(400) // 20) % 2 == 0, 100.0, -100.0)[:, None]
    wild[:, 1] = calm[:, 1] = 0.3
    outs, ended = [], []
    for actions in (wild, calm):
        vec = FlexArmVector(2, robot="deluca", target=TARGET, episode_s=1.0)
        vec.reset(seed=0)
        steps = [vec.step(a) for a in actions]
        outs.append(np.array([s[0][1] for s in steps]))
        ended.append(any(s[2][0] for s in steps))
    assert ended == [True, False]
    np.testing.assert_array_equal(outs[0], outs[1])


def test_a_parameter_spread_gives_each_arm_its_own_parameters_and_is_reproducible():
    actions = np.full((50, 4, 2), 0.5)
    seen = []
    for seed in (1, 1, 2):
        vec = FlexArmVector(4, max_effort=1.0, target=TARGET, spread=0.3, parameter_seed=seed)
        vec.reset(seed=0)
        seen.append(np.array([vec.step(a)[0] for a in actions]))
    assert np.array_equal(seen[0], seen[1])
    assert not np.array_equal(seen[0], seen[2])
    last = seen[0][-1]
    assert len({tuple(row) for row in last}) == 4  # four different arms


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_envs": 0}, "num_envs must be"),
        ({"num_envs": 2, "spread": 1.5}, "spread must be"),
        ({"num_envs": 2, "initial_noise": -1.0}, "initial_noise"),
        ({"num_envs": 2, "robot": "nope"}, "robot nope"),
    ],
)
def test_bad_arguments_are_one_clear_error(kwargs, message):
    with pytest.raises(EnvConfigError, match=message):
        FlexArmVector(**kwargs)


def test_bad_actions_are_refused_and_not_applied():
    vec = FlexArmVector(2, max_effort=1.0)
    vec.reset(seed=0)
    before = vec.x.copy()
    for bad in (np.zeros((2, 3)), np.zeros(2), np.array([[np.nan, 0.0], [0.0, 0.0]])):
        with pytest.raises(ValueError, match="finite torques"):
            vec.step(bad)
    assert np.array_equal(vec.x, before)


def test_each_arm_may_have_its_own_fixed_target():
    targets = [[0.1, 0.2], [-0.3, 0.0], [0.25, -0.1]]
    vec = FlexArmVector(3, target=targets, max_effort=1.0, episode_s=0.002)
    obs, _ = vec.reset(seed=0)
    layout = vec.arm.layout
    assert np.array_equal(obs[:, layout.target], targets)
    for _ in range(3):  # through an autoreset: the same targets again
        obs, *_ = vec.step(np.zeros((3, 2)))
    assert np.array_equal(obs[:, layout.target], targets)
    with pytest.raises(EnvConfigError, match="a target per arm"):
        FlexArmVector(2, target=targets)
