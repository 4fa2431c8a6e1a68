"""Learn a linear policy for the flexible arm, then run it through the ROS suite.

Augmented random search (Mania, Guy & Recht, 2018, "basic random search" with the top
directions, V1-t) on a linear policy τ = W · obs over the vectorised Gymnasium
environment (``flexlink_control.envs``), numpy only:

1. every iteration draws one target, perturbs W in ``--directions`` random directions
   both ways (2 × directions arms of one ``FlexArmVector``, all with that target: the
   same conditions for each pair), runs one episode, and steps W along the best
   directions' return differences;
2. the learned W, the untrained policy (W = 0: no torque) and the joint PD baseline
   (``deluca_joint_pd_disturbed``'s gains, itself a linear W) are evaluated on the same
   fixed targets;
3. W is written as the ``policy`` plugin's file, and the suite runs it in lockstep
   through ``launch.py`` (the policy plugin in the controller node, the simulator node,
   the recorder); ``report.py`` gives its metrics.

    .venv/bin/python examples/learn_to_reach.py --out runs/learn    # ~2 min here
    .venv/bin/python examples/learn_to_reach.py --iterations 3 --no-suite   # a smoke run

Prints the return of every iteration (the learning curve) and a table of the three
policies' returns; writes ``curve.json``, ``policy.npz``, the experiment file, the bag
and the report under ``--out``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from flexlink_control.envs import FlexArmVector

ROOT = Path(__file__).resolve().parents[1]
ROBOT = "deluca"
MAX_EFFORT = 1.0  # [N m]: the action bound while learning, and the suite's max_effort
EPISODE_S = 3.0
TARGET_RANGE = 0.3  # [rad]
#: deluca_joint_pd_disturbed's gains
PD_KP, PD_KD = np.array([1.9, 0.3]), np.array([1.5, 0.08])


def episode_returns(policies: np.ndarray, targets: np.ndarray, seed: int) -> np.ndarray:
    """The return of one episode of each linear policy ``(P, n, d)``, policy p on target
    ``targets[p]`` [rad]: the rewards summed until its arm's episode ended."""
    env = FlexArmVector(
        len(policies), ROBOT, "set_point", target=targets.tolist(), max_effort=MAX_EFFORT, episode_s=EPISODE_S
    )
    obs, _ = env.reset(seed=seed)
    limit = env.arm.max_effort
    total = np.zeros(len(policies))
    running = np.ones(len(policies), dtype=bool)
    while running.any():
        actions = np.clip(np.einsum("pnd,pd->pn", policies, obs), -limit, limit)
        obs, reward, terminated, truncated, _ = env.step(actions)
        total += np.where(running, reward, 0.0)
        running &= ~(terminated | truncated)
    return total


def pd_policy(d: int, n: int = 2) -> np.ndarray:
    """Joint PD as W: τ = K_p (θ_d − θ) − K_d θ̇ (the obs is θ, θ̇, strain, θ_d)."""
    W = np.zeros((n, d))
    W[:, :n] = -np.diag(PD_KP)
    W[:, n : 2 * n] = -np.diag(PD_KD)
    W[:, 3 * n : 4 * n] = np.diag(PD_KP)
    return W


def train(
    iterations: int, directions: int, top: int, step: float, noise: float, seed: int, checks: np.ndarray
) -> tuple[np.ndarray, list[dict[str, float]]]:
    """ARS; the learning curve is the mean return of W (before each step) over the fixed
    ``checks`` targets, run in the same batch as the iteration's perturbations."""
    rng = np.random.default_rng(seed)
    n, d = 2, 4 * 2  # θ, θ̇, one base strain per link, θ_d
    W = np.zeros((n, d))
    curve = []
    for it in range(iterations):
        target = rng.uniform(-TARGET_RANGE, TARGET_RANGE, n)
        deltas = rng.standard_normal((directions, n, d))
        policies = np.concatenate(
            [W + noise * deltas, W - noise * deltas, np.repeat(W[None], len(checks), 0)]
        )
        targets = np.vstack([np.tile(target, (2 * directions, 1)), checks])
        returns = episode_returns(policies, targets, seed=it)
        plus, minus = returns[:directions], returns[directions : 2 * directions]
        score = float(returns[2 * directions :].mean())
        best = np.argsort(np.maximum(plus, minus))[-top:]
        sigma = np.std(np.concatenate([plus[best], minus[best]])) or 1.0
        W = W + step / (top * sigma) * np.einsum("k,knd->nd", plus[best] - minus[best], deltas[best])
        curve.append({"iteration": it, "mean_return": score})
        print(f"learn: iteration {it:3d}  mean return over the check targets {score:9.4f}", flush=True)
    return W, curve


def evaluate(policies: dict[str, np.ndarray], targets: np.ndarray) -> dict[str, float]:
    """Mean return of each policy over the same targets (one batch)."""
    names = list(policies)
    stacked = np.concatenate([np.repeat(policies[k][None], len(targets), 0) for k in names])
    returns = episode_returns(stacked, np.tile(targets, (len(names), 1)), seed=1000)
    return {
        name: float(returns[i * len(targets) : (i + 1) * len(targets)].mean()) for i, name in enumerate(names)
    }


def run_suite(out: Path, W: np.ndarray, target: np.ndarray) -> dict[str, object]:
    """The learned policy through the suite in lockstep, and report.py's metrics."""
    np.savez(out / "policy.npz", W=W, b=np.zeros(W.shape[0]))
    experiment = {
        "experiment": {
            "name": "deluca_learned_policy",
            "description": "deluca: a linear policy learned by examples/learn_to_reach.py",
            "preset": ROBOT,
            "duration": EPISODE_S,
            "rate_hz": 1000.0,
            "setpoint": [float(t) for t in target],
            "controller": {
                "name": "policy",
                "policy": "flexlink_control.laws.policy:LinearPolicy",
                "policy_file": "policy.npz",
                "max_effort": [MAX_EFFORT, MAX_EFFORT],
            },
            "simulator": {"max_effort": [MAX_EFFORT, MAX_EFFORT]},
        }
    }
    path = out / "deluca_learned_policy.yaml"
    path.write_text(yaml.safe_dump(experiment, sort_keys=False), encoding="utf-8")
    bag = out / "bag"
    launch = [sys.executable, "-m", "flexlink_control.cli.launch", str(path), "--lockstep", "--bag", str(bag)]
    subprocess.run(launch, check=True)
    report = [sys.executable, "-m", "flexlink_control.cli.report", str(bag), "--out", str(out / "report")]
    subprocess.run([*report, "--no-animation"], check=True)
    metrics = json.loads((out / "report" / "metrics.json").read_text(encoding="utf-8"))
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out", type=Path, default=Path("runs/learn"), help="where to write (default runs/learn)"
    )
    parser.add_argument("--iterations", type=int, default=60, help="ARS iterations (default 60)")
    parser.add_argument("--directions", type=int, default=8, help="random directions per iteration (8)")
    parser.add_argument("--top", type=int, default=4, help="best directions used per step (4)")
    parser.add_argument("--step", type=float, default=0.02, help="step size α (0.02)")
    parser.add_argument("--noise", type=float, default=0.05, help="exploration noise ν (0.05)")
    parser.add_argument("--seed", type=int, default=0, help="the seed of everything drawn (0)")
    parser.add_argument("--no-suite", action="store_true", help="learn and evaluate only")
    args = parser.parse_args(argv)
    if not (args.iterations >= 1 and 1 <= args.top <= args.directions and args.step > 0 and args.noise > 0):
        parser.error("give --iterations >= 1, 1 <= --top <= --directions, --step > 0 and --noise > 0")
    args.out.mkdir(parents=True, exist_ok=True)
    targets = np.random.default_rng(args.seed + 1).uniform(-TARGET_RANGE, TARGET_RANGE, (8, 2))
    start = time.monotonic()
    W, curve = train(args.iterations, args.directions, args.top, args.step, args.noise, args.seed, targets)
    learned_s = time.monotonic() - start
    d = W.shape[1]
    returns = evaluate({"untrained": np.zeros_like(W), "learned": W, "joint_pd": pd_policy(d)}, targets)
    print(f"learn: {args.iterations} iterations in {learned_s:.0f} s; mean return over 8 targets:")
    for name, value in returns.items():
        print(f"  {name:<10} {value:9.4f}")
    result: dict[str, object] = {"curve": curve, "returns": returns, "learn_s": learned_s, "W": W.tolist()}
    if not args.no_suite:
        result["suite_metrics"] = run_suite(args.out, W, targets[0])
        print(f"learn: through the suite in lockstep: {args.out / 'report' / 'metrics.json'}")
    (args.out / "curve.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    np.savez(args.out / "policy.npz", W=W, b=np.zeros(W.shape[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
