"""examples/learn_to_reach.py: random search learns over the vectorised env, and the
learned policy, run through the ROS suite in lockstep by the policy plugin, moves the
arm exactly as it did in the environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml
from ros_harness import fresh_domain_id

from flexlink_control.envs import FlexArm
from flexlink_control.laws.policy import LinearPolicy
from flexlink_msgs_py.bag.reader import read_run

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "learn_to_reach.py"


def test_the_learned_policy_beats_the_untrained_one_and_the_suite_runs_it_as_the_env_did(tmp_path):
    out = tmp_path / "learn"
    env = {**os.environ, "ROS_DOMAIN_ID": str(fresh_domain_id())}
    run = subprocess.run(
        [sys.executable, str(EXAMPLE), "--iterations", "3", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=env,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads((out / "curve.json").read_text())
    assert [p["iteration"] for p in result["curve"]] == [0, 1, 2]
    returns = result["returns"]
    assert returns["learned"] > returns["untrained"]  # seed 0: -0.092 against -0.153
    assert result["curve"][0]["mean_return"] == returns["untrained"]  # W = 0 before the first step
    assert "suite_metrics" in result
    # the suite's run, state for state: the env with the same policy, target and bound
    experiment = yaml.safe_load((out / "deluca_learned_policy.yaml").read_text())["experiment"]
    policy = LinearPolicy(out / "policy.npz")
    arm = FlexArm("deluca", target=experiment["setpoint"], max_effort=1.0, episode_s=experiment["duration"])
    obs, _ = arm.reset(seed=0)
    states = [arm.sim.x.copy()]
    for _ in range(round(experiment["duration"] * 1000)):
        obs, *_ = arm.step(np.clip(policy(obs), -1.0, 1.0))
        states.append(arm.sim.x.copy())
    N = arm.arm.model.n_coordinates
    recorded = read_run(out / "bag").true_state
    assert recorded is not None
    assert np.array_equal(recorded.position, np.array(states)[:, :N])
    assert np.array_equal(recorded.velocity, np.array(states)[:, N:])
