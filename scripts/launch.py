#!/usr/bin/env python3
"""Start a flexlink suite from an experiment file: simulator, controller, recorder.

    scripts/launch.py experiments/seed_5_2_5_1_inverse_dynamics.yaml --lockstep --duration 10 --bag DIR

By default every node is its own process, over DDS (discovery limited to this host
unless ``--network``); ``--in-process`` runs them in one process on one executor. The
run ends when the simulator has simulated ``duration`` seconds: the recorder gets a
moment to drain, then every node is stopped with SIGINT, and the bag is closed. Ctrl-C
(or SIGTERM) stops every child and closes the bag. If a node dies, the others are
stopped and the exit status is non-zero. No child outlives the launcher: each one gets
SIGTERM if the launcher itself is killed.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from flexlink_msgs_py import topics

EXIT_USAGE, EXIT_NODE_FAILED = 2, 1

CONTROLLERS = {
    # name: (module, class, node name, state topic subscribed from the simulator or estimator)
    "inverse_dynamics": (
        "flexlink_control.inverse_dynamics_node",
        "InverseDynamicsNode",
        "inverse_dynamics_controller",
    ),
}
STATE_TOPICS = {"truth": "sim/true_state", "estimate": "state_estimate"}
# start order: consumers first (the simulator waits for them in lockstep)
NODE_ORDER = ("recorder", *[c[2] for c in CONTROLLERS.values()], "estimator", "simulator")


class ExperimentError(ValueError):
    """An experiment file is missing, malformed, or asks for something that does not exist."""


@dataclass(frozen=True)
class Experiment:
    name: str
    preset: str
    duration: float
    rate_hz: float
    state_source: str
    setpoint: list[float]
    controller: dict[str, Any]
    simulator: dict[str, Any] = field(default_factory=dict)
    estimator: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    source: str = ""


_TOP_KEYS = {
    "name",
    "description",
    "preset",
    "duration",
    "rate_hz",
    "state_source",
    "setpoint",
    "controller",
    "simulator",
    "estimator",
}


def load_experiment(path: Path) -> Experiment:
    """Read and validate an experiment file; errors name the key."""
    where = str(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"{where}: no such file") from None
    except yaml.YAMLError as exc:
        raise ExperimentError(f"{where}: not valid YAML: {exc}") from exc
    if not isinstance(doc, Mapping) or not isinstance(doc.get("experiment"), Mapping):
        raise ExperimentError(f"{where}: expected a top-level 'experiment:' mapping")
    e = doc["experiment"]
    unknown = sorted(set(e) - _TOP_KEYS)
    if unknown:
        raise ExperimentError(
            f"{where}: experiment.{unknown[0]}: unknown key (known: {', '.join(sorted(_TOP_KEYS))})"
        )

    def need(key: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
        if key not in e:
            if default is None:
                raise ExperimentError(f"{where}: experiment.{key}: missing")
            return default
        value = e[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ExperimentError(f"{where}: experiment.{key}: expected {kind}, got {value!r}")
        return value

    duration = float(need("duration", (int, float)))
    rate = float(need("rate_hz", (int, float), 1000.0))
    if not duration > 0.0 or not rate > 0.0:
        raise ExperimentError(f"{where}: experiment.duration and rate_hz must be > 0")
    setpoint = need("setpoint", list)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in setpoint):
        raise ExperimentError(f"{where}: experiment.setpoint: expected a list of numbers, got {setpoint!r}")
    controller = dict(need("controller", Mapping))
    if controller.get("name") not in CONTROLLERS:
        raise ExperimentError(
            f"{where}: experiment.controller.name: {controller.get('name')!r} is not one of "
            f"{', '.join(CONTROLLERS)}"
        )
    source = need("state_source", str, "truth")
    if source not in STATE_TOPICS:
        raise ExperimentError(f"{where}: experiment.state_source: must be truth or estimate, got {source!r}")
    simulator = dict(need("simulator", Mapping, {})) if "simulator" in e else {}
    estimator = dict(need("estimator", Mapping, {})) if "estimator" in e else {}
    return Experiment(
        name=str(need("name", str)),
        preset=str(need("preset", str)),
        duration=duration,
        rate_hz=rate,
        state_source=source,
        setpoint=[float(v) for v in setpoint],
        controller=controller,
        simulator=simulator,
        estimator=estimator,
        description=str(e.get("description", "")),
        source=where,
    )


def node_parameters(
    exp: Experiment, lockstep: bool, bag: Path | None, storage: str
) -> dict[str, dict[str, Any]]:
    """ROS parameters of each node of the suite."""
    mode = "lockstep" if lockstep else "realtime"
    ctrl = {k: v for k, v in exp.controller.items() if k != "name"}
    ctrl.setdefault("preset", exp.preset)
    ctrl.update(mode=mode, state_source=exp.state_source, setpoint=exp.setpoint, use_sim_time=lockstep)
    if lockstep:  # the simulator, and the recorder when there is one
        ctrl["lockstep_command_subscribers"] = 1 + (bag is not None)
    subscribers = dict.fromkeys(topics.SIMULATOR_TOPICS, 0)
    if bag is not None:
        for t in topics.SIMULATOR_TOPICS:
            subscribers[t] += 1
        if lockstep:
            subscribers["/clock"] += 1  # the recorder's sim-time clock subscription
    estimate = exp.state_source == "estimate"
    est: dict[str, Any] = {}
    if estimate:
        est = dict(exp.estimator)
        est.setdefault("preset", exp.preset)
        est.update(mode=mode, rate_hz=exp.rate_hz, use_sim_time=lockstep)
        if lockstep:  # the controller, and the recorder when there is one
            est["lockstep_output_subscribers"] = 1 + (bag is not None)
            est["lockstep_aux_subscribers"] = int(bag is not None)
        subscribers["joint_states"] += 1
        if est.get("measurements") == "joints+strain":
            subscribers["strain"] += 1
        if lockstep:
            subscribers["/clock"] += 1  # the estimator's sim-time clock subscription
    else:
        subscribers["sim/true_state"] += 1  # the controller on the truth
    if lockstep:
        subscribers["/clock"] += 1  # the controller's sim-time clock subscription
    sim = dict(exp.simulator)
    sim.update(
        preset=exp.preset,
        mode=mode,
        rate_hz=exp.rate_hz,
        duration=exp.duration,
        lockstep_subscribers=[f"{t}={c}" for t, c in subscribers.items() if c > 0],
    )
    params = {"simulator": sim, CONTROLLERS[exp.controller["name"]][2]: ctrl}
    if estimate:
        params["estimator"] = est
    if bag is not None:
        params["recorder"] = {"bag": str(bag), "storage": storage, "mode": mode, "use_sim_time": lockstep}
    return params


def _die_with_parent() -> None:  # runs in the child before exec
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def run_processes(exp: Experiment, params: dict[str, dict[str, Any]], env: dict[str, str]) -> int:
    modules = {
        "simulator": "flexlink_sim.simulator_node",
        "recorder": "flexlink_msgs_py.recorder_node",
        "estimator": "flexlink_estimation.estimator_node",
    }
    for module, _cls, node in CONTROLLERS.values():
        modules[node] = module
    order = [n for n in NODE_ORDER if n in params]
    children: dict[str, subprocess.Popen[bytes]] = {}
    stop = {"signal": 0}
    signal.signal(signal.SIGTERM, lambda signum, _f: stop.update(signal=signum))
    with tempfile.TemporaryDirectory(prefix="flexlink_launch_") as tmp:
        try:
            for node in order:
                file = Path(tmp) / f"{node}.yaml"
                file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params[node]}}))
                cmd = [
                    sys.executable,
                    "-m",
                    modules[node],
                    "--ros-args",
                    "-r",
                    f"__node:={node}",
                    "--params-file",
                    str(file),
                ]
                children[node] = subprocess.Popen(
                    cmd, env=env, start_new_session=True, preexec_fn=_die_with_parent
                )
            while not stop["signal"]:
                sim_rc = children["simulator"].poll()
                dead = {
                    n: p.returncode for n, p in children.items() if n != "simulator" and p.poll() is not None
                }
                if dead:
                    print(
                        f"launch: {', '.join(f'{n} exited with {rc}' for n, rc in dead.items())}; stopping",
                        file=sys.stderr,
                    )
                    return EXIT_NODE_FAILED
                if sim_rc is not None:
                    if sim_rc != 0:
                        print(f"launch: simulator exited with {sim_rc}; stopping", file=sys.stderr)
                        return EXIT_NODE_FAILED
                    time.sleep(0.5)  # let the recorder drain what is in flight
                    return _stop_all(children, expect_clean=True)
                time.sleep(0.05)
            print(f"launch: signal {stop['signal']}, stopping", file=sys.stderr)
            return 128 + stop["signal"]
        except KeyboardInterrupt:
            print("launch: interrupted, stopping", file=sys.stderr)
            return 130
        finally:
            _stop_all(children, expect_clean=False)


def _stop_all(children: Mapping[str, subprocess.Popen[bytes]], expect_clean: bool) -> int:
    """SIGINT every live child (controllers and simulator first, the recorder last), escalate."""
    rc = 0
    for name in sorted(children, key=lambda n: n == "recorder"):
        proc = children[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.terminate()
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        if expect_clean and proc.returncode not in (0, -signal.SIGINT):
            print(f"launch: {name} exited with {proc.returncode}", file=sys.stderr)
            rc = EXIT_NODE_FAILED
    return rc


def run_in_process(exp: Experiment, params: dict[str, dict[str, Any]]) -> int:
    import importlib

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": 0}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _f: stop.update(signal=signum))
    classes = {
        "simulator": ("flexlink_sim.simulator_node", "SimulatorNode"),
        "recorder": ("flexlink_msgs_py.recorder_node", "RecorderNode"),
        "estimator": ("flexlink_estimation.estimator_node", "EstimatorNode"),
    }
    for module, cls, node in CONTROLLERS.values():
        classes[node] = (module, cls)
    executor = EventsExecutor()
    nodes: dict[str, Any] = {}
    try:
        for name in NODE_ORDER:
            if name not in params:
                continue
            module, cls = classes[name]
            factory = getattr(importlib.import_module(module), cls)
            overrides = [Parameter(k, value=v) for k, v in params[name].items()]
            nodes[name] = factory(name, parameter_overrides=overrides)
            executor.add_node(nodes[name])
        sim = nodes["simulator"]
        while not sim.done and not stop["signal"]:
            executor.spin_once(timeout_sec=0.1)
        drain_until = time.monotonic() + 0.5
        while time.monotonic() < drain_until and not stop["signal"]:
            executor.spin_once(timeout_sec=0.05)
        return 0 if sim.done else 128 + stop["signal"]
    finally:
        if "recorder" in nodes:
            nodes["recorder"].close()
        executor.shutdown()
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("experiment", type=Path, help="experiment YAML (see experiments/)")
    parser.add_argument("--lockstep", action="store_true", help="lockstep timing (default: real time)")
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides the experiment)")
    parser.add_argument("--bag", type=Path, help="record a rosbag2 into this new directory")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage")
    parser.add_argument("--in-process", action="store_true", help="all nodes in one process")
    parser.add_argument(
        "--controller", choices=sorted(CONTROLLERS), help="override the experiment's controller"
    )
    parser.add_argument("--state-source", choices=sorted(STATE_TOPICS), help="override the state source")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the suite (0-232)")
    parser.add_argument("--network", action="store_true", help="discover beyond localhost")
    args = parser.parse_args(argv)
    try:
        exp = load_experiment(args.experiment)
    except ExperimentError as exc:
        print(f"launch: {exc}", file=sys.stderr)
        return EXIT_USAGE
    changes: dict[str, Any] = {}
    if args.duration is not None:
        if not args.duration > 0:
            parser.error("--duration must be > 0")
        changes["duration"] = args.duration
    if args.controller:
        changes["controller"] = {**exp.controller, "name": args.controller}
    if args.state_source:
        changes["state_source"] = args.state_source
    if changes:
        from dataclasses import replace

        exp = replace(exp, **changes)
    if args.bag is not None and args.bag.exists():
        print(f"launch: --bag {args.bag} exists already; give a new directory", file=sys.stderr)
        return EXIT_USAGE
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    env = dict(os.environ)
    if args.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    if not args.network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.update({k: v for k, v in env.items() if k.startswith("ROS_")})
    params = node_parameters(exp, args.lockstep, args.bag, args.storage)
    mode = "lockstep" if args.lockstep else "real time"
    form = "in one process" if args.in_process else "as separate processes"
    print(
        f"launch: {exp.name} ({exp.preset}, {exp.controller['name']}, {mode}, {exp.duration:g} s) {form}",
        flush=True,
    )
    start = time.monotonic()
    rc = run_in_process(exp, params) if args.in_process else run_processes(exp, params, env)
    wall = time.monotonic() - start
    if rc == 0:
        where = f"; bag: {args.bag}" if args.bag else ""
        print(f"launch: done in {wall:.1f} s wall ({exp.duration / wall:.2f}× real time){where}", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
