"""flexlink_control.laws.policy: a policy sees in the suite what it saw in the env, and
every way a policy can be wrong is one clear error."""

from __future__ import annotations

import numpy as np
import pytest

from flexlink_control.envs import FlexArm
from flexlink_control.laws import plugins
from flexlink_control.laws.policy import (
    LinearPolicy,
    PolicyController,
    PolicyGains,
    load_policy,
    observation_vector,
    zero_policy,
)
from flexlink_control.laws.protocol import LawError, Reference, Sample

pytestmark = pytest.mark.unit


def _linear(tmp_path, n: int = 2, size: int = 8, seed: int = 0):
    rng = np.random.default_rng(seed)
    path = tmp_path / "policy.npz"
    np.savez(path, W=rng.normal(size=(n, size)), b=rng.normal(size=n))
    return path


def test_the_law_gives_the_torque_the_policy_gives_in_the_env(tmp_path):
    """The law builds the env's observation from the suite's sample (θ, θ̇, base strain,
    θ_d): the policy's torque is the same, bit for bit."""
    policy = LinearPolicy(_linear(tmp_path))
    env = FlexArm("deluca", target=[0.5, -0.2], max_effort=5.0, initial_noise=0.1)
    obs, _ = env.reset(seed=3)
    for _ in range(30):
        obs, *_ = env.step(np.clip(policy(obs), -5.0, 5.0))
    law = PolicyController(PolicyGains("in this test", "", policy), 2)
    N = env.arm.model.n_coordinates
    q, qd = env.sim.x[:N], env.sim.x[N:]
    sample = Sample(
        0.03, q[:2], qd[:2], strain=env.arm.strain_matrix @ q, strain_rate=env.arm.strain_matrix @ qd
    )
    reference = Reference.of_finite(np.array([0.5, -0.2]), np.zeros(2), np.zeros(2))
    assert np.array_equal(law.compute(sample, reference).tau, policy(obs))
    layout = env.arm.layout
    assert np.array_equal(
        observation_vector(obs[layout.theta], obs[layout.theta_dot], obs[layout.strain], obs[layout.target]),
        obs,
    )


def test_the_plugin_is_registered_and_loads_a_linear_policy_from_its_file(tmp_path):
    plugin = plugins.get("policy")
    assert plugin.name == "policy"
    path = _linear(tmp_path)
    gains = plugin.make_gains(
        {"policy": "flexlink_control.laws.policy:LinearPolicy", "policy_file": str(path)}
    )
    assert isinstance(gains.policy, LinearPolicy)
    default = plugin.make_gains({"policy": "flexlink_control.laws.policy:zero_policy", "policy_file": ""})
    assert default.policy is zero_policy
    assert np.array_equal(zero_policy(np.ones(8)), np.zeros(2))


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("no_colon", "package.module:name"),
        ("no_such_module_here:f", "No module named"),
        ("numpy:no_such_thing", "has no attribute"),
        ("math:pi", "is not callable"),
    ],
)
def test_a_policy_that_cannot_be_loaded_is_one_clear_error(path, message):
    with pytest.raises(plugins.PluginError, match=message):
        load_policy(path)


def test_a_policy_file_that_is_not_one_is_one_clear_error(tmp_path):
    for name, content in (("missing.npz", None), ("junk.npz", b"not a zip")):
        path = tmp_path / name
        if content is not None:
            path.write_bytes(content)
        with pytest.raises(plugins.PluginError, match="policy_file"):
            LinearPolicy(path)
    bad = tmp_path / "shape.npz"
    np.savez(bad, W=np.zeros((2, 8)), b=np.zeros(3))
    with pytest.raises(plugins.PluginError, match="W must be"):
        LinearPolicy(bad)
    nan = tmp_path / "nan.npz"
    np.savez(nan, W=np.full((2, 8), np.nan), b=np.zeros(2))
    with pytest.raises(plugins.PluginError, match="finite"):
        LinearPolicy(nan)


@pytest.mark.parametrize(
    "output", [np.zeros(3), np.array([np.nan, 0.0]), "torque", None], ids=["size", "nan", "str", "none"]
)
def test_a_torque_that_is_not_one_is_a_law_error(output):
    law = PolicyController(PolicyGains("in this test", "", lambda obs: output), 2)
    sample = Sample(0.0, np.zeros(2), np.zeros(2), strain=np.zeros(2), strain_rate=np.zeros(2))
    with pytest.raises(LawError, match="torque"):
        law.compute(sample, Reference.of_finite(np.zeros(2), np.zeros(2), np.zeros(2)))
    no_strain = Sample(0.0, np.zeros(2), np.zeros(2))
    with pytest.raises(LawError, match="strain"):
        law.compute(no_strain, Reference.of_finite(np.zeros(2), np.zeros(2), np.zeros(2)))
