#!/usr/bin/env python3
"""Start a flexlink suite from an experiment file: simulator, estimator, controllers, recorder.

    scripts/launch.py experiments/seed_5_2_5_1_inverse_dynamics.yaml --lockstep --duration 10 --bag DIR

The experiment's ``controller`` is loaded active; those under ``standby`` (and
``--standby NAME ...``) are loaded configured but inactive, following the state, so
``scripts/switch_controller.py --to NAME`` can swap them in while the suite runs.

By default every node is its own process, over DDS (discovery limited to this host
unless ``--network``); ``--in-process`` runs them in one process on one executor.
``--namespace /arm1`` puts every node and topic of the suite under ``/arm1``, ``/clock``
and ``/diagnostics`` included, so suites in one domain do not hear each other.

``--only`` starts part of the suite, for a suite split across hosts (the simulator and
recorder on the robot computer, the estimator and controllers on a control PC, each
side with ``--network`` and the same domain; docs/reliability.md). The part without the
simulator runs until Ctrl-C or SIGTERM, which is then its normal end (exit 0). The
run ends when the simulator has simulated ``duration`` seconds: the recorder gets a
moment to drain, then every node is stopped with SIGINT, and the bag is closed. Ctrl-C
(or SIGTERM) stops every child and closes the bag. If a node dies, the others are
stopped and the exit status is non-zero. No child outlives the launcher: each one gets
SIGTERM if the launcher itself is killed.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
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

from flexlink_control.registry import CONTROLLERS
from flexlink_msgs_py import topics

EXIT_USAGE, EXIT_NODE_FAILED = 2, 1

STATE_TOPICS = topics.STATE_SOURCES
# start order: consumers first (the simulator waits for them in lockstep)
NODE_ORDER = ("recorder", *[c.node for c in CONTROLLERS.values()], "estimator", "simulator")
CONTACT_KEYS = {"point": "contact_point", "normal": "contact_normal", "stiffness": "contact_stiffness"}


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
    standby: list[dict[str, Any]] = field(default_factory=list)
    contact: dict[str, Any] = field(default_factory=dict)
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
    "standby",
    "contact",
    "simulator",
    "estimator",
}
_CONTACT_FIELDS = {"point", "normal", "stiffness", "damping"}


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
    controller = _controller(where, "experiment.controller", need("controller", Mapping))
    standby_list = need("standby", list, [])
    standby = [_controller(where, f"experiment.standby[{i}]", c) for i, c in enumerate(standby_list)]
    loaded = [controller["name"], *[c["name"] for c in standby]]
    if len(set(loaded)) != len(loaded):
        raise ExperimentError(
            f"{where}: experiment.standby: each controller can be loaded once, got {loaded}"
        )
    contact = dict(need("contact", Mapping, {})) if "contact" in e else {}
    unknown = sorted(set(contact) - _CONTACT_FIELDS)
    if unknown:
        raise ExperimentError(
            f"{where}: experiment.contact.{unknown[0]}: unknown key "
            f"(known: {', '.join(sorted(_CONTACT_FIELDS))})"
        )
    if "force" in loaded and not contact:
        raise ExperimentError(f"{where}: experiment.contact: the force controller needs a contact surface")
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
        standby=standby,
        contact=contact,
        simulator=simulator,
        estimator=estimator,
        description=str(e.get("description", "")),
        source=where,
    )


def _controller(where: str, key: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ExperimentError(f"{where}: {key}: expected a mapping with a 'name', got {value!r}")
    if value.get("name") not in CONTROLLERS:
        raise ExperimentError(
            f"{where}: {key}.name: {value.get('name')!r} is not one of {', '.join(CONTROLLERS)}"
        )
    source = value.get("state_source")
    if source is not None and source not in STATE_TOPICS:
        raise ExperimentError(f"{where}: {key}.state_source: must be truth or estimate, got {source!r}")
    return dict(value)


def node_parameters(
    exp: Experiment, lockstep: bool, bag: Path | None, storage: str, namespace: str = "/"
) -> dict[str, dict[str, Any]]:
    """ROS parameters of each node of the suite, keyed by node name.

    In lockstep, every publisher is told how many subscribers it must see matched
    before it starts (``lockstep_subscribers``, ``lockstep_*_subscribers``): a sample sent
    before a subscriber matched would be lost to it."""
    mode = "lockstep" if lockstep else "realtime"
    recorder = int(bag is not None)
    subscribers = dict.fromkeys(topics.SIMULATOR_TOPICS, 0)
    if recorder:
        for t in topics.SIMULATOR_TOPICS:
            subscribers[t] += 1
        if lockstep:
            subscribers["/clock"] += 1  # the recorder's sim-time clock subscription
    params: dict[str, dict[str, Any]] = {}
    on_estimate = 0
    contact = {CONTACT_KEYS[k]: v for k, v in exp.contact.items() if k in CONTACT_KEYS}
    for i, spec in enumerate([exp.controller, *exp.standby]):
        info = CONTROLLERS[spec["name"]]
        ctrl = {k: v for k, v in spec.items() if k != "name"}
        ctrl.setdefault("preset", exp.preset)
        ctrl.setdefault("state_source", exp.state_source)
        ctrl.setdefault("setpoint", exp.setpoint)
        if spec["name"] == "force":
            for k, v in contact.items():
                ctrl.setdefault(k, v)
            ctrl.setdefault("rate_hz", exp.rate_hz)
        ctrl.update(mode=mode, use_sim_time=lockstep, initial_state="active" if i == 0 else "inactive")
        if lockstep:  # the simulator, and the recorder when there is one
            ctrl["lockstep_command_subscribers"] = 1 + recorder
            subscribers["/clock"] += 1  # its sim-time clock subscription
        if "state" in info.inputs:
            if ctrl["state_source"] == "estimate":
                on_estimate += 1
            else:
                subscribers["sim/true_state"] += 1
        for kind, topic in (("joints", "joint_states"), ("strain", "strain")):
            if kind in info.inputs:
                subscribers[topic] += 1
        params[info.node] = ctrl
    if on_estimate:
        est = dict(exp.estimator)
        est.setdefault("preset", exp.preset)
        est.update(mode=mode, rate_hz=exp.rate_hz, use_sim_time=lockstep)
        if lockstep:  # the controllers on the estimate, and the recorder
            est["lockstep_output_subscribers"] = on_estimate + recorder
            est["lockstep_aux_subscribers"] = recorder
            subscribers["/clock"] += 1  # the estimator's sim-time clock subscription
        subscribers["joint_states"] += 1
        if est.get("measurements") == "joints+strain":
            subscribers["strain"] += 1
        params["estimator"] = est
    sim = dict(exp.simulator)
    if exp.contact:
        sim.update(contact, contact_enabled=True)
        if "damping" in exp.contact:
            sim["contact_damping"] = exp.contact["damping"]
    sim.update(
        preset=exp.preset,
        mode=mode,
        rate_hz=exp.rate_hz,
        duration=exp.duration,
        lockstep_subscribers=[f"{t}={c}" for t, c in subscribers.items() if c > 0],
    )
    params["simulator"] = sim
    if bag is not None:
        described = {**dataclasses.asdict(exp), "mode": mode, "namespace": namespace}
        params["recorder"] = {
            "bag": str(bag),
            "storage": storage,
            "mode": mode,
            "use_sim_time": lockstep,
            "experiment": yaml.safe_dump(described, sort_keys=False),
        }
    return params


#: Fast DDS over UDP only, unless the caller's environment says otherwise. With its
#: shared-memory transport, a publisher stalled for ~1 s whenever a subscriber process was
#: killed (2 of 6 SIGKILLed controllers froze the simulator 1.0 s; over UDP 0 of 8, the
#: watchdog zeroed the torque in 43–57 ms: tests/integration/test_faults.py). Throughput
#: was the same either way (../shared/ROS2_NOTES.md).
TRANSPORT_ENV = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def namespace_remaps(namespace: str) -> list[str]:
    """Remap rules that put a suite in ``namespace``: ``__ns`` moves the nodes and with them
    the relative topics, and the other two move the absolute ones, ``/clock`` (each suite's
    simulator has its own) and ``/diagnostics``. None for the root namespace."""
    if namespace == "/":
        return []
    return [f"__ns:={namespace}", *(f"{t}:={namespace}{t}" for t in (topics.CLOCK, topics.DIAGNOSTICS))]


def check_namespace(namespace: str) -> str | None:
    """Why ``namespace`` is not a valid ROS 2 node namespace, or None."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as exc:
        return f"--namespace {namespace!r}: {str(exc).splitlines()[0]}"
    return None


def _die_with_parent() -> None:  # runs in the child before exec
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


@dataclass(frozen=True)
class Scheduling:
    """Opt-in real-time scheduling: SCHED_FIFO at ``priority`` (0: the default policy).
    Threads a node starts later (Fast DDS's) inherit it. (CPU pinning was measured and left
    out: the simulator on one CPU and the rest on the other gave 25 % late steps at 1 kHz
    against 2.5 % unpinned.)"""

    priority: int = 0

    def apply(self) -> None:
        """Apply to the calling process."""
        if self.priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))


def check_scheduling(priority: int) -> str | None:
    """Why SCHED_FIFO at ``priority`` is not allowed here, or None (tried on this process,
    then undone)."""
    if not priority:
        return None
    low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not low <= priority <= high:
        return f"--sched-fifo must be in {low}..{high}"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (
            "--sched-fifo: this user may not use SCHED_FIFO (EPERM). Run as root, grant "
            "CAP_SYS_NICE, or allow it in /etc/security/limits.conf (e.g. '@realtime - rtprio 90' "
            "and add the user to 'realtime'); or run without --sched-fifo"
        )
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return None


#: what ``--only`` accepts: a node, or "controllers" for every controller the suite loads
PARTS = ("simulator", "recorder", "estimator", "controllers", *CONTROLLERS)


def select_nodes(params: Mapping[str, Any], only: list[str]) -> list[str]:
    """The node names of the parts ``only`` names, in start order.

    Raises:
        ExperimentError: a part is not in this suite (e.g. the estimator when no controller
            uses the estimate, the recorder without ``--bag``).
    """
    chosen: set[str] = set()
    for part in only:
        if part == "controllers":
            nodes = [c.node for c in CONTROLLERS.values() if c.node in params]
        else:
            nodes = [CONTROLLERS[part].node if part in CONTROLLERS else part]
        missing = [n for n in nodes if n not in params]
        if missing or not nodes:
            suite = ", ".join(n for n in NODE_ORDER if n in params)
            raise ExperimentError(f"--only {part}: not part of this suite (it runs {suite})")
        chosen.update(nodes)
    return [n for n in NODE_ORDER if n in chosen]


def run_processes(
    exp: Experiment,
    params: dict[str, dict[str, Any]],
    env: dict[str, str],
    sched: Scheduling = Scheduling(),
    namespace: str = "/",
) -> int:
    modules = {
        "simulator": "flexlink_sim.simulator_node",
        "recorder": "flexlink_msgs_py.recorder_node",
        "estimator": "flexlink_estimation.estimator_node",
    }
    for info in CONTROLLERS.values():
        modules[info.node] = info.module
    order = [n for n in NODE_ORDER if n in params]
    children: dict[str, subprocess.Popen[bytes]] = {}
    stop = {"signal": 0}
    # SIGINT too (unless ignored, as a shell without job control starts background jobs): a
    # flag, not KeyboardInterrupt, so a second Ctrl-C cannot break off stopping the children
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, lambda signum, _f: stop.update(signal=signum))
    partial = "simulator" not in params  # runs until a signal: its normal end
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
                    *[arg for rule in namespace_remaps(namespace) for arg in ("-r", rule)],
                    "--params-file",
                    str(file),
                ]

                def prepare() -> None:  # in the child, before exec
                    _die_with_parent()
                    sched.apply()

                children[node] = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=prepare)
            while not stop["signal"]:
                sim_rc = children["simulator"].poll() if not partial else None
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
            return _stop_all(children, expect_clean=True) if partial else 128 + stop["signal"]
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


def run_in_process(
    exp: Experiment, params: dict[str, dict[str, Any]], sched: Scheduling = Scheduling(), namespace: str = "/"
) -> int:
    import importlib

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from flexlink_msgs_py.runner import freeze_heap

    sched.apply()  # before rclpy starts its threads, so they inherit it
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": 0}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _f: stop.update(signal=signum))
    classes = {
        "simulator": ("flexlink_sim.simulator_node", "SimulatorNode"),
        "recorder": ("flexlink_msgs_py.recorder_node", "RecorderNode"),
        "estimator": ("flexlink_estimation.estimator_node", "EstimatorNode"),
    }
    for info in CONTROLLERS.values():
        classes[info.node] = (info.module, info.cls)
    executor = EventsExecutor()
    nodes: dict[str, Any] = {}
    try:
        for name in NODE_ORDER:
            if name not in params:
                continue
            module, cls = classes[name]
            factory = getattr(importlib.import_module(module), cls)
            overrides = [Parameter(k, value=v) for k, v in params[name].items()]
            remaps = [arg for rule in namespace_remaps(namespace) for arg in ("-r", rule)]
            nodes[name] = factory(
                name, parameter_overrides=overrides, cli_args=["--ros-args", *remaps] if remaps else None
            )
            executor.add_node(nodes[name])
        sim = nodes.get("simulator")  # None: part of a suite, ended by a signal
        freeze_heap()
        while not (sim is not None and sim.done) and not stop["signal"]:
            executor.spin_once(timeout_sec=0.1)
        drain_until = time.monotonic() + 0.5
        while time.monotonic() < drain_until and not stop["signal"]:
            executor.spin_once(timeout_sec=0.05)
        return 0 if sim is None or sim.done else 128 + stop["signal"]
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
        "--controller",
        choices=sorted(CONTROLLERS),
        help="the controller active at start (default: the experiment's)",
    )
    parser.add_argument(
        "--standby",
        nargs="+",
        choices=sorted(CONTROLLERS),
        default=[],
        metavar="NAME",
        help="controllers loaded inactive, ready for scripts/switch_controller.py",
    )
    parser.add_argument("--state-source", choices=sorted(STATE_TOPICS), help="override the state source")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the suite (0-232)")
    parser.add_argument(
        "--namespace",
        default="/",
        help="ROS namespace of every node and topic of the suite, /clock and /diagnostics "
        "included (default /)",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=PARTS,
        metavar="PART",
        help="start only these parts of the suite, for a suite split across hosts: simulator, "
        "recorder, estimator, controllers or a controller's name (with --network)",
    )
    parser.add_argument("--network", action="store_true", help="discover beyond localhost")
    parser.add_argument(
        "--sched-fifo",
        type=int,
        default=0,
        metavar="PRIO",
        help="run every node under SCHED_FIFO at this priority (1-99; off by default; needs root, "
        "CAP_SYS_NICE or an rtprio limit)",
    )
    args = parser.parse_args(argv)
    problem = check_scheduling(args.sched_fifo) or check_namespace(args.namespace)
    if problem:
        print(f"launch: {problem}", file=sys.stderr)
        return EXIT_USAGE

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
    if args.controller and args.controller != exp.controller["name"]:
        # the experiment's gains belong to its controller; a standby entry keeps its own
        given = {c["name"]: c for c in exp.standby}
        changes["controller"] = given.get(args.controller, {"name": args.controller})
        changes["standby"] = [c for c in exp.standby if c["name"] != args.controller]
    standby = list(changes.get("standby", exp.standby))
    active = changes.get("controller", exp.controller)["name"]
    for name in args.standby:
        if name != active and name not in [c["name"] for c in standby]:
            standby.append({"name": name})
    if args.standby:
        changes["standby"] = standby
    if "force" in [active, *[c["name"] for c in standby]] and not exp.contact:
        print(
            f"launch: {exp.source}: the force controller needs the experiment's 'contact' surface",
            file=sys.stderr,
        )
        return EXIT_USAGE
    if args.state_source:
        changes["state_source"] = args.state_source
    if changes:
        exp = dataclasses.replace(exp, **changes)
    if args.bag is not None and args.bag.exists():
        print(f"launch: --bag {args.bag} exists already; give a new directory", file=sys.stderr)
        return EXIT_USAGE
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    env = dict(os.environ)
    env.update({k: v for k, v in TRANSPORT_ENV.items() if k not in os.environ})
    if args.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    if not args.network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "FASTDDS_"))})
    params = node_parameters(exp, args.lockstep, args.bag, args.storage, args.namespace)
    if args.only:
        try:
            params = {n: params[n] for n in select_nodes(params, args.only)}
        except ExperimentError as exc:
            print(f"launch: {exc}", file=sys.stderr)
            return EXIT_USAGE
    mode = "lockstep" if args.lockstep else "real time"
    form = "in one process" if args.in_process else "as separate processes"
    print(
        f"launch: {exp.name} ({exp.preset}, {exp.controller['name']}"
        + "".join(f", {c['name']} standby" for c in exp.standby)
        + f", {mode}, {exp.duration:g} s) {form}"
        + (f" in {args.namespace}" if args.namespace != "/" else "")
        + (f"; only {', '.join(params)}" if args.only else ""),
        flush=True,
    )
    sched = Scheduling(args.sched_fifo)
    start = time.monotonic()
    if args.in_process:
        rc = run_in_process(exp, params, sched, args.namespace)
    else:
        rc = run_processes(exp, params, env, sched, args.namespace)
    wall = time.monotonic() - start
    if rc == 0:
        where = f"; bag: {args.bag}" if "recorder" in params else ""
        if "simulator" in params:
            print(
                f"launch: done in {wall:.1f} s wall ({exp.duration / wall:.2f}× real time){where}", flush=True
            )
        else:
            print(f"launch: stopped after {wall:.1f} s wall{where}", flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
