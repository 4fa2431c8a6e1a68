#!/usr/bin/env python3
"""Performance benchmarks of flexlink: a table on stdout and every figure as JSON.

    .venv/bin/python scripts/bench.py [--json bench/results.json] [--smoke]

Each case is a fixed amount of work, so runs are comparable (~3 min in all):

- ``core``: the pure core, with no ROS, as the nodes run it (compiled kernels attached:
  :meth:`flexlink_sim.model.dynamics.ArmModel.compile`) and as the numpy reference
  (``*_numpy``). One RK4 step of each preset's dynamics, one Kalman-filter step
  (predict and update, re-linearised), and one ``compute`` of each controller. These
  are µs per call, as percentiles over repeated blocks.
- ``lockstep``: simulated seconds per wall second of the §5.3.4.2 chain (simulator →
  estimator → sliding mode), in the real-time host without and with the recorder
  recording every topic, and as separate processes without it.
  The speed is taken between the simulator's first and last JSON progress records
  (``launch.py --progress-json``, :mod:`flexlink_msgs_py.runtime.progress`), so start-up and
  discovery are not counted.
- ``realtime``: the same chain on the wall clock for 6 s: as three processes at 500 Hz
  and 1 kHz (also under SCHED_FIFO when this machine allows it); in the real-time host,
  recording every topic, at 1 and 2 kHz (its loop thread under SCHED_FIFO, as it asks by
  default) and at 1 kHz without SCHED_FIFO. A host row adds the host's own figures
  (:mod:`flexlink_control.suite.tick_stats`): overruns, tick-work percentiles, stages.
  A late step is one at whose tick the answer to the previous step's state (the
  ``joint_command`` stamped with it) had not arrived; the latency is a command's arrival
  minus the publication of the state it answers (exact, from the stamps). Both come from
  the simulator's final JSON record. CPU % per process is sampled from /proc between
  the first and last progress records. Beside each row, the same chain with empty
  callbacks (``scripts/bare_chain.py``: the same topics, sizes, QoS, spin loop and
  transport), run right after it: what rclpy and Fast DDS allow here.
- ``startup``: a fresh process that builds one node and exits, with an empty numba
  cache (cold: the kernels compile) and then with it filled (warm).
- ``batched``: arm-steps per second of B arms stepped together by
  ``flexlink_sim.simulation.population`` (RK4, 1 ms), B = 1, 100, 1000, 10 000, compiled (the
  default) and, at the largest B, the numpy reference (``…_numpy``).

``--smoke`` runs every case briefly (each real-time form at its first rate only) and
applies no threshold; the test suite runs it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from datetime import UTC, datetime
from functools import partial
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from flexlink_control.laws.energy import EnergyController, EnergyGains
from flexlink_control.laws.force import ForceController, ForceGains
from flexlink_control.laws.inverse_dynamics import InverseDynamicsController, InverseDynamicsGains
from flexlink_control.laws.protocol import Controller, Reference, Sample
from flexlink_control.laws.sliding_mode import SlidingModeController, SlidingModeGains
from flexlink_control.suite.wiring import check_scheduling
from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig
from flexlink_msgs_py.runtime import proc_stats, progress
from flexlink_sim.compiled.dynamics import attach
from flexlink_sim.model.contact import ContactSurface
from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.params import load_preset
from flexlink_sim.simulation.population import ArmPopulation

ROOT = Path()  # experiments/ is the working directory's (the repository's)
DT = 1e-3
PERCENTILES = (50, 90, 99)
FIFO_PRIORITY = 50
VERSIONS = ("numpy", "scipy", "filterpy", "rosbags", "ros-rclpy", "ros-rmw-fastrtps-cpp")


def machine() -> dict[str, Any]:
    versions: dict[str, str | None] = {}
    for name in VERSIONS:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "versions": versions,
    }


def time_call(fn: Callable[[], object], calls: int, blocks: int) -> dict[str, float]:
    """µs per call: ``blocks`` timed blocks of ``calls`` calls each, after a warm-up."""
    for _ in range(max(1, calls // 10)):
        fn()
    per_call = []
    for _ in range(blocks):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        per_call.append((time.perf_counter() - start) / calls * 1e6)
    values = np.array(per_call)
    return {f"p{p}_us": float(np.percentile(values, p)) for p in PERCENTILES} | {"calls": calls * blocks}


def _model(preset: str) -> ArmModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonPhysicalModelWarning)
        return build_model(load_preset(preset))


def core_cases(calls: int, blocks: int) -> dict[str, dict[str, float]]:
    """The pure core at a representative state: what the nodes run (compiled kernels
    attached to the model), and the numpy reference beside it (``*_numpy``)."""
    out: dict[str, dict[str, float]] = {}
    for preset in ("book", "deluca"):
        reference, model = _model(preset), _model(preset)
        compiled = attach(model)
        n, N = model.n_links, model.n_coordinates
        x = np.zeros(2 * N)
        x[:n] = (0.3, 0.5)
        x[n:N] = 1e-3
        tau = np.array([0.01, -0.01])
        rows = np.zeros((4, n))
        out[f"rk4_step/{preset}"] = time_call(
            partial(compiled.rk4, x, tau, np.zeros(n), rows, 0.0, DT, 1), calls, blocks
        )
        out[f"rk4_step_numpy/{preset}"] = time_call(
            partial(rk4_step, dynamics, 0.0, x, DT, tau, reference), calls, blocks
        )
        z = np.zeros(2 * n)
        for name, kf in (
            (f"filter_step/{preset}", ArmKalmanFilter(model, FilterConfig(dt=DT))),
            (f"filter_step_numpy/{preset}", ArmKalmanFilter(reference, FilterConfig(dt=DT), compiled=False)),
        ):

            def filter_step(kf: ArmKalmanFilter = kf, tau: np.ndarray = tau, z: np.ndarray = z) -> None:
                kf.predict(tau)
                kf.update(z)

            out[name] = time_call(filter_step, calls, blocks)

        q, qd = x[:N], x[N:]
        sample = Sample(0.0, q[:n], qd[:n], q=q, qd=qd, strain=np.full(n, 1e-3))
        reference_sp = Reference.setpoint(np.array([1.0, 1.4]))
        ones = np.ones(n)
        laws: dict[str, Controller] = {
            "inverse_dynamics": InverseDynamicsController(model, InverseDynamicsGains(10 * ones, 10 * ones)),
            "sliding_mode": SlidingModeController(model, SlidingModeGains(3 * ones, ones, ones, "sat", 0.05)),
            "energy": EnergyController(EnergyGains(ones, ones, ones)),
            "force": ForceController(
                model,
                ContactSurface(np.array([0.8, 0.0]), np.array([1.0, 0.0]), 1000.0),
                ForceGains(2 * ones, 0.5 * ones),
                DT,
                force=0.5,
            ),
        }
        for name, law in laws.items():
            out[f"control_step/{name}/{preset}"] = time_call(
                partial(law.compute, sample, reference_sp), calls, blocks
            )
    return out


def startup_cases(smoke: bool) -> dict[str, dict[str, float]]:
    """Wall time of a fresh process that builds one node and exits (imports, model and
    compiled kernels included): with an empty numba cache (cold) and with the cache that
    run left (warm)."""
    programs = {
        "simulator": "from flexlink_sim.node.simulator_node import SimulatorNode as N",
        "estimator": "from flexlink_estimation.node.estimator_node import EstimatorNode as N",
        "sliding_mode": "from flexlink_control.node.controller_node import PluginControllerNode\n"
        "from functools import partial\n"
        "N = partial(PluginControllerNode, controller='sliding_mode')",
    }
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for name, line in programs.items():
            code = f"import rclpy\nrclpy.init()\n{line}\nN().destroy_node()\nrclpy.shutdown()\n"
            times = {}
            for temperature in ("cold", "warm"):
                start = time.monotonic()
                subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
                times[f"{temperature}_s"] = round(time.monotonic() - start, 3)
            out[name] = times
            if smoke:
                break
    return out


def bare_chain(rate_hz: float, duration: float, processes: bool, domain_id: int) -> dict[str, Any]:
    """The transport's floor: scripts/bare_chain.py, the same chain with empty callbacks."""
    cmd = [sys.executable, "-m", "flexlink_control.cli.bare_chain", "--rate", f"{rate_hz:g}"]
    cmd += ["--duration", f"{duration:g}", "--domain-id", str(domain_id)]
    if not processes:
        cmd.append("--in-process")
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=duration + 120, check=False)
    done = progress.parse_lines(out.stdout, progress.DONE)
    if out.returncode != 0 or not done:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    r = done[-1]
    commanded = int(r["commanded_steps"])
    return {
        "late_percent": 100.0 * int(r["late_commands"]) / max(commanded, 1),
        "latency_p50_us": r["command_latency_p50_us"],
        "latency_p99_us": r["command_latency_p99_us"],
        "timer_overruns": int(r["missed_periods"]),
    }


def lockstep_speed(
    experiment: Path, duration: float, processes: bool, domain_id: int, bag: Path | None = None
) -> dict[str, Any]:
    """Steady-state lockstep speed of one experiment through launch.py, recording every
    topic into ``bag`` if given."""
    cmd = [sys.executable, "-m", "flexlink_control.cli.launch", str(experiment), "--lockstep"]
    cmd.append("--progress-json")
    cmd += ["--duration", f"{duration:g}", "--domain-id", str(domain_id)]
    cmd += ["--form", "processes" if processes else "host"]
    cmd += ["--bag", str(bag)] if bag is not None else []
    start = time.monotonic()
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    wall = time.monotonic() - start
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    points = [(r["wall_time"], r["sim_time_s"]) for r in progress.parse_lines(out.stdout, progress.PROGRESS)]
    steady = None
    if len(points) >= 2 and points[-1][0] > points[0][0]:
        steady = (points[-1][1] - points[0][1]) / (points[-1][0] - points[0][0])
    host = progress.parse_lines(out.stdout, progress.HOST)
    return {
        "simulated_s": duration,
        "wall_s": wall,
        "overall_speed": duration / wall,
        "steady_speed": steady,
        "progress_lines": len(points),
        "recorded": bag is not None,
        **({"host": host[-1]} if host else {}),
    }


def _cpu_seconds(pid: int) -> tuple[str, float] | None:
    """(node or program name, user + system CPU seconds) of a live process."""
    name, cpu = proc_stats.node_name(pid), proc_stats.cpu_seconds(pid)
    return None if name is None or cpu is None else (name, cpu)


def realtime_loop(
    experiment: Path,
    rate_hz: float,
    duration: float,
    processes: bool,
    domain_id: int,
    tuning: tuple[str, ...] = (),
    record: bool = False,
) -> dict[str, Any]:
    """One real-time run of the chain: late steps and command latency from the simulator,
    CPU per process sampled from /proc over the steady part (between the simulator's first
    and last progress lines, so imports and discovery are not counted)."""
    doc = yaml.safe_load(experiment.read_text())
    doc["experiment"]["rate_hz"] = rate_hz
    with tempfile.TemporaryDirectory() as tmp:
        exp = Path(tmp) / "chain.yaml"
        exp.write_text(yaml.safe_dump(doc))
        log = Path(tmp) / "log.txt"
        cmd = [sys.executable, "-m", "flexlink_control.cli.launch", str(exp), "--duration", f"{duration:g}"]
        cmd.append("--progress-json")
        cmd += ["--domain-id", str(domain_id), *tuning, "--form", "processes" if processes else "host"]
        cmd += ["--bag", str(Path(tmp) / "bag")] if record else []
        samples: dict[str, list[tuple[float, float]]] = {}
        with log.open("w") as sink:
            proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + duration + 120.0
            while proc.poll() is None and time.monotonic() < deadline:
                now = time.time()
                for pid in [proc.pid, *proc_stats.children(proc.pid)]:
                    got = _cpu_seconds(pid)
                    if got is not None:
                        samples.setdefault(got[0], []).append((now, got[1]))
                time.sleep(0.2)
            if proc.poll() is None:
                proc.kill()
                proc.wait()
                raise RuntimeError(f"{' '.join(cmd)} did not finish")
        text = log.read_text()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{text[-2000:]}")
    finished = progress.parse_lines(text, progress.DONE)
    if not finished:
        raise RuntimeError(f"no 'done' record from the simulator:\n{text[-2000:]}")
    done = finished[-1]
    points = [r["wall_time"] for r in progress.parse_lines(text, progress.PROGRESS)]
    start, end = (points[0], points[-1]) if len(points) >= 2 else (0.0, float("inf"))
    cpu = {}
    for name, series in samples.items():
        inside = [(t, c) for t, c in series if start <= t <= end]
        if not processes and name not in ("launch.py", "recorder"):
            continue  # in the host, launch.py holds every node but the recorder
        if len(inside) >= 2 and inside[-1][0] > inside[0][0]:
            cpu[name] = round(100.0 * (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0]), 1)
    commanded = int(done["commanded_steps"])
    return {
        "rate_hz": rate_hz,
        "simulated_s": duration,
        "steps": int(done["steps"]),
        "commanded_steps": commanded,
        "late_steps": int(done["late_commands"]),
        "late_percent": 100.0 * int(done["late_commands"]) / max(commanded, 1),
        # the figure before commands were stamped: steps with no command at all by the tick
        "no_command_percent": 100.0 * int(done.get("steps_without_command", 0)) / max(commanded, 1),
        "timer_overruns": int(done["missed_periods"]),
        "watchdog_trips": int(done["watchdog_trips"]),
        "commands": int(done["command_latency_count"]),
        "latency_p50_us": done["command_latency_p50_us"],
        "latency_p99_us": done["command_latency_p99_us"],
        "latency_max_us": done["command_latency_max_us"],
        "cpu_percent": cpu,
        "recorded": record,
        **({"host": host[-1]} if (host := progress.parse_lines(text, progress.HOST)) else {}),
    }


def batched_cases(sizes: tuple[int, ...], arm_steps: int) -> dict[str, dict[str, float]]:
    """Arm-steps per second of B deluca (and book) arms stepped together (RK4, 1 ms),
    compiled at every B, and in numpy at the largest."""
    out: dict[str, dict[str, float]] = {}
    for preset in ("deluca", "book"):
        model = _model(preset)
        n, N = model.n_links, model.n_coordinates
        cases = [(size, True) for size in sizes] + [(sizes[-1], False)]
        for size, compiled in cases:
            pop = ArmPopulation(model, size, compiled=compiled)
            x = np.zeros((2 * N, size))
            x[:n] = np.array([0.3, 0.5])[:, None]
            x[n:N] = 1e-3
            u = np.full((n, size), 0.01)
            steps = max(3, min(2_000, arm_steps // size))  # one arm: 2 000 steps, not 200 000
            pop.step(0.0, x, u, DT)  # warm-up
            start = time.perf_counter()
            for k in range(steps):
                x = pop.step(k * DT, x, u, DT)
            wall = time.perf_counter() - start
            name = f"{preset}/{size}" + ("" if compiled else "_numpy")
            out[name] = {"arms": size, "steps": steps, "arm_steps_per_s": size * steps / wall}
    return out


def env_cases(sizes: tuple[int, ...], env_steps: int) -> dict[str, dict[str, float]]:
    """Env-steps per second of the Gymnasium environments on deluca (1 ms a step, zero
    torque after a reset): ``FlexArm`` alone, and ``FlexArmVector`` of N arms on the
    batched core (observation, reward, termination and autoreset included)."""
    from flexlink_control.envs import FlexArm, FlexArmVector

    out: dict[str, dict[str, float]] = {}
    env = FlexArm("deluca", max_effort=1.0, episode_s=1e3)
    env.reset(seed=0)
    steps = max(200, min(5_000, env_steps))
    start = time.perf_counter()
    for _ in range(steps):
        env.step(np.zeros(2))
    out["single"] = {"arms": 1, "steps": steps, "env_steps_per_s": steps / (time.perf_counter() - start)}
    for size in sizes:
        vec = FlexArmVector(size, "deluca", max_effort=1.0, episode_s=1e3)
        vec.reset(seed=0)
        actions = np.zeros((size, 2))
        vec.step(actions)  # warm-up
        steps = max(3, min(2_000, env_steps // size))
        start = time.perf_counter()
        for _ in range(steps):
            vec.step(actions)
        wall = time.perf_counter() - start
        out[f"vector/{size}"] = {"arms": size, "steps": steps, "env_steps_per_s": size * steps / wall}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", type=Path, help="write the results here (e.g. bench/results.json)")
    parser.add_argument("--smoke", action="store_true", help="every case briefly, for CI (no thresholds)")
    parser.add_argument("--domain-id", type=int, default=90, help="ROS_DOMAIN_ID of the suites (default 90)")
    args = parser.parse_args(argv)
    # real time 6 s per run (6 000 steps at 1 kHz; 10 s made bench.py ~4 min, the limit is 3)
    calls, blocks, duration, rt_duration = (20, 3, 1.0, 1.0) if args.smoke else (60, 11, 10.0, 6.0)
    started = time.monotonic()
    sizes, arm_steps = ((1, 100), 2_000) if args.smoke else ((1, 100, 1000, 10_000), 200_000)
    results: dict[str, Any] = {
        "generated_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "smoke": args.smoke,
        "machine": machine(),
    }
    print(f"bench: core ({calls} calls × {blocks} blocks per case)", flush=True)
    results["core"] = core_cases(calls, blocks)
    print(f"{'case':<40} {'p50 [µs]':>10} {'p90':>10} {'p99':>10}")
    for name, r in results["core"].items():
        print(f"{name:<40} {r['p50_us']:>10.1f} {r['p90_us']:>10.1f} {r['p99_us']:>10.1f}")
    # the three-node chain of the issue: the seed's §5.3.4.2 run without its standby controller
    doc = yaml.safe_load((ROOT / "experiments" / "seed_5_3_4_2_sliding_mode.yaml").read_text())
    doc["experiment"].pop("standby", None)
    results["lockstep"] = {"experiment": "seed_5_3_4_2_sliding_mode without standby"}
    print(f"bench: lockstep, simulator → estimator → sliding mode, {duration:g} s simulated", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        experiment = Path(tmp) / "chain.yaml"
        experiment.write_text(yaml.safe_dump(doc))
        for form, processes, record in (
            ("host", False, False),
            ("host+recorder", False, True),
            ("processes", True, False),
        ):
            bag = Path(tmp) / f"lockstep_{form}" if record else None
            r = lockstep_speed(experiment, duration, processes, args.domain_id, bag)
            results["lockstep"][form] = r
            steady = f"{r['steady_speed']:.2f}×" if r["steady_speed"] is not None else "—"
            work = r.get("host", {})
            tick = f"  tick p50 {work['work_p50_us']} p99 {work['work_p99_us']} µs" if work else ""
            print(
                f"lockstep {form:<14} steady {steady:>7}  overall {r['overall_speed']:.2f}× "
                f"({r['wall_s']:.1f} s wall){tick}"
            )
        results["realtime"] = {"experiment": results["lockstep"]["experiment"]}
        print(
            f"bench: real time, same chain, {rt_duration:g} s per run; late = a step whose answer had not "
            "arrived; latency = command arrival − publication of the state it answers (stamped)",
            flush=True,
        )
        header = f"{'form':<22} {'rate':>6} {'late %':>8} {'p50 µs':>8} {'p99 µs':>8} {'max µs':>8}"
        print(header + "  bare: late %, p50, p99 µs  CPU % per process")
        # the host records every topic (its target), asks SCHED_FIFO itself, and runs to 2 kHz
        forms: list[tuple[str, bool, tuple[str, ...], tuple[float, ...]]] = [
            ("processes", True, (), (500.0, 1000.0)),
            ("host+recorder", False, (), (1000.0, 2000.0)),
            ("host+recorder,no_fifo", False, ("--sched-fifo", "0"), (1000.0,)),
        ]
        refused = check_scheduling(FIFO_PRIORITY)
        if refused is None:
            forms.insert(
                1, ("processes+sched_fifo", True, ("--sched-fifo", str(FIFO_PRIORITY)), (500.0, 1000.0))
            )
        else:
            results["realtime"]["sched_fifo_skipped"] = refused
            print(f"(SCHED_FIFO case skipped: {refused})")
        bares: dict[tuple[float, bool], dict[str, Any]] = {}  # the same bare chain: run once
        for form, processes, tuning, rates in forms:
            for rate in rates[:1] if args.smoke else rates:  # smoke: every form, at its first rate
                record = form.startswith("host+recorder")
                r = realtime_loop(experiment, rate, rt_duration, processes, args.domain_id, tuning, record)
                if (rate, processes) not in bares:  # the bare chain has no scheduling or recorder
                    bares[rate, processes] = bare_chain(rate, rt_duration, processes, args.domain_id)
                bare = bares[rate, processes]
                r["bare"] = bare
                results["realtime"][f"{form}/{rate:g}Hz"] = r
                cpu = ", ".join(f"{k.removesuffix('_node')} {v:g}" for k, v in r["cpu_percent"].items())
                if "host" in r:
                    h = r["host"]
                    cpu += (
                        f"; host: overruns {h['overrun_percent']:.2f} %, tick p50 {h['work_p50_us']} "
                        f"p99 {h['work_p99_us']} p99.9 {h['work_p999_us']} µs"
                    )
                print(
                    f"{form:<22} {rate:>6g} {r['late_percent']:>8.2f} {r['latency_p50_us'] or 0:>8.0f} "
                    f"{r['latency_p99_us'] or 0:>8.0f} {r['latency_max_us'] or 0:>8.0f}  "
                    f"{bare['late_percent']:>5.2f} {bare['latency_p50_us'] or 0:>5.0f} "
                    f"{bare['latency_p99_us'] or 0:>5.0f}   {cpu}",
                    flush=True,
                )
    print(
        "bench: start-up of one node process (imports, model, kernels), numba cache cold / warm", flush=True
    )
    results["startup"] = startup_cases(args.smoke)
    for name, r in results["startup"].items():
        print(f"startup {name:<20} cold {r['cold_s']:>6.2f} s   warm {r['warm_s']:>6.2f} s")
    print(f"bench: batched core, RK4 at 1 ms, {arm_steps:,} arm-steps per size", flush=True)
    results["batched"] = batched_cases(sizes, arm_steps)
    for name, r in results["batched"].items():
        print(f"batched {name:<20} {r['arm_steps_per_s']:>14,.0f} arm-steps/s")
    env_sizes = (1, 64) if args.smoke else (1, 64, 1024, 8192)
    print(f"bench: Gymnasium environments, deluca, 1 ms a step, {arm_steps:,} env-steps per size", flush=True)
    results["envs"] = env_cases(env_sizes, arm_steps)
    for name, r in results["envs"].items():
        print(f"env {name:<24} {r['env_steps_per_s']:>14,.0f} env-steps/s")
    results["wall_s"] = round(time.monotonic() - started, 1)
    print(f"bench: done in {results['wall_s']:.0f} s", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2), encoding="utf-8")
        print(f"bench: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
