"""The suite wiring: from an experiment to each node's parameters, and the runs.

:func:`node_parameters` gives every node of a suite its parameters. In lockstep each
publisher must see its subscribers matched before it sends (a sample sent before a
subscriber matched would be lost to it): those counts come from the nodes' topologies
(:mod:`flexlink_msgs_py.topology`, one pure function per node in
:data:`~flexlink_control.suite.registry.NODES`), never from a list written here.
:func:`run_host` runs them in the real-time host (:mod:`flexlink_control.suite.host`: one
process, one loop, the recorder beside it), :func:`run_processes` each as a process.
:mod:`flexlink_control.cli.launch` (``flexlink-launch``) is the command line over this module.
"""

from __future__ import annotations

import ctypes
import dataclasses
import difflib
import importlib
import importlib.metadata
import json
import os
import shlex
import signal
import subprocess
import sys
import sysconfig
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from flexlink_control.laws import plugins
from flexlink_control.suite import access_policy as security
from flexlink_control.suite import node_processes
from flexlink_control.suite.experiment import CONTACT_KEYS, EXTERNAL, Experiment, ExperimentError
from flexlink_control.suite.registry import CONTROLLERS, NODES, ControllerInfo
from flexlink_msgs_py import topics
from flexlink_msgs_py.codec.command_topics import COMMAND_TOPICS
from flexlink_msgs_py.errors import EXIT_CONFIG, ConfigurationError
from flexlink_msgs_py.parameters.table import ParameterError
from flexlink_msgs_py.runtime import fastdds, proc_stats, progress
from flexlink_msgs_py.runtime.namespaces import namespace_remaps
from flexlink_msgs_py.topology import Topology, publisher_counts, subscriber_counts
from flexlink_sim.model.params import effort_beyond_limit, load_preset
from flexlink_sim.node.command_inputs import check_source
from flexlink_sim.simulation.command_claim import HANDOFF

__all__ = [
    "EXIT_NODE_FAILED",
    "LOCKSTEP_SETTLE_S",
    "PARTS",
    "TRANSPORT_ENV",
    "Scheduling",
    "check_priority",
    "check_scheduling",
    "command_lines",
    "drain",
    "executable",
    "hosts_recorder",
    "node_parameters",
    "ros_arguments",
    "run_host",
    "run_processes",
    "select_nodes",
    "topologies",
    "with_profile",
    "write_parameter_files",
]

EXIT_NODE_FAILED = 1

#: Fast DDS over UDP only, unless the caller's environment says otherwise. With its
#: shared-memory transport, a publisher stalled for ~1 s whenever a subscriber process was
#: killed (2 of 6 SIGKILLed controllers froze the simulator 1.0 s; over UDP 0 of 8, the
#: watchdog zeroed the torque in 43–57 ms: tests/integration/test_faults.py). Throughput
#: was the same either way (../shared/ROS2_NOTES.md).
TRANSPORT_ENV = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}

#: lockstep with an outside controller: how long the simulator waits, once everything is
#: matched from its side, before step 0, for the readers' side of discovery (a recorder
#: across hosts matched the estimator's writer ~1.3 s after the writer matched it, and
#: lost the first 256 estimates; the recorder now says when its readers have matched)
LOCKSTEP_SETTLE_S = 2.0

#: what ``--only`` accepts: a node, or "controllers" for every controller the suite loads
PARTS = ("simulator", "recorder", "estimator", "controllers", *CONTROLLERS)


def _controller_parameters(
    exp: Experiment, spec: Mapping[str, Any], mode: str, active: bool
) -> dict[str, Any]:
    ctrl = {k: v for k, v in spec.items() if k != "name"}
    ctrl["controller"] = spec["name"]  # the plugin a node hosts (a built-in node checks it is its own)
    ctrl.setdefault("preset", exp.preset)
    ctrl.setdefault("state_source", exp.state_source)
    ctrl.setdefault("setpoint", exp.setpoint)
    if spec["name"] == "force":
        for k, v in exp.contact.items():
            if k in CONTACT_KEYS:
                ctrl.setdefault(CONTACT_KEYS[k], v)
    if "rate_hz" in CONTROLLERS[spec["name"]].table:  # a law designed or sampled at the rate
        ctrl.setdefault("rate_hz", exp.rate_hz)
    lockstep = mode == "lockstep"
    ctrl.update(mode=mode, use_sim_time=lockstep, initial_state="active" if active else "inactive")
    return ctrl


def _base_parameters(
    exp: Experiment, lockstep: bool, bag: Path | None, storage: str, namespace: str
) -> dict[str, dict[str, Any]]:
    """Each node's parameters before the lockstep counts, keyed by node name, in start order."""
    mode = "lockstep" if lockstep else "realtime"
    params: dict[str, dict[str, Any]] = {}
    ours = [c for c in [exp.controller, *exp.standby] if c["name"] != EXTERNAL]  # no node for it
    for i, spec in enumerate(ours):
        params[CONTROLLERS[spec["name"]].node] = _controller_parameters(exp, spec, mode, active=i == 0)
    on_estimate = any(
        "state" in CONTROLLERS[spec["name"]].inputs and ctrl["state_source"] == "estimate"
        for spec, ctrl in zip(ours, params.values(), strict=True)
    )
    if on_estimate:
        est = dict(exp.estimator)
        est.setdefault("preset", exp.preset)
        est.update(mode=mode, rate_hz=exp.rate_hz, use_sim_time=lockstep)
        params["estimator"] = est
    sim = dict(exp.simulator)
    if exp.contact:
        sim.update(
            {CONTACT_KEYS[k]: v for k, v in exp.contact.items() if k in CONTACT_KEYS}, contact_enabled=True
        )
        if "damping" in exp.contact:
            sim["contact_damping"] = exp.contact["damping"]
    sim.update(preset=exp.preset, mode=mode, rate_hz=exp.rate_hz, duration=exp.duration)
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
    return {name: params[name] for name in NODES if name in params}


def _wait_for_the_recorder(params: dict[str, dict[str, Any]]) -> None:
    """A recorder of its own process: it says 'ready' once each of its readers has matched
    the suite's publishers of its topic (``ready_publishers``), and step 0 waits for that
    (the simulator's ``wait_for_recorder``), so the bag starts at step 0 in both modes. A
    reader that matches after the first samples gets them repaired only while the writer
    still holds them (keep-last), and a split suite's recorder once missed the estimator's
    first steps so. An outside controller is not waited for (it is the user's)."""
    nodes = topologies(params)
    recorded = set(nodes["recorder"].subscribes)
    publishers = publisher_counts(topo for name, topo in nodes.items() if name != "recorder")
    params["recorder"]["ready_publishers"] = [
        f"{t}={c}" for t, c in sorted(publishers.items()) if t in recorded and c > 0
    ]
    params["simulator"]["wait_for_recorder"] = True


def topologies(params: Mapping[str, Mapping[str, Any]]) -> dict[str, Topology]:
    """Each node's topology under its parameters."""
    return {name: NODES[name].topology(p, bool(p.get("use_sim_time", False))) for name, p in params.items()}


def hosts_recorder(hosted: bool, lockstep: bool) -> bool:
    """Whether the real-time host records the bag itself: in lockstep (the throughput of a
    study: one process a run, the bag written by a call), not in real time (an observer
    in its own process, off the loop's core)."""
    return hosted and lockstep


def node_parameters(
    exp: Experiment,
    lockstep: bool,
    bag: Path | None,
    storage: str,
    namespace: str = "/",
    progress_json: bool = False,
    external_node: str = "",
    hosted: bool = False,
) -> dict[str, dict[str, Any]]:
    """ROS parameters of each node of the suite, keyed by node name, in start order
    (consumers first: in lockstep the simulator waits for them).

    In lockstep every publisher is told how many subscribers it must see matched before
    it starts: the simulator for each topic it publishes (``start_subscribers``), the
    estimator for its outputs, each controller for its commands; and the simulator waits
    for every controller's command publisher (``lockstep_command_publishers``). The counts are the
    subscriptions over the suite's topologies. ``progress_json``: the simulator prints its
    progress as JSON lines (:mod:`flexlink_msgs_py.runtime.progress`), for scripts that follow it.
    ``external_node``: with an external controller, the only node the simulator takes
    commands from (its ``command_source``). ``hosted``: for the real-time host
    (:mod:`flexlink_control.suite.host`): the counts are of the subscribers outside it
    (the recorder, an outside controller), and its estimator and controllers are not on
    sim time themselves (the host sets their clocks from the simulator's)."""
    params = _base_parameters(exp, lockstep, bag, storage, namespace)
    if "recorder" in params and not hosts_recorder(hosted, lockstep):
        _wait_for_the_recorder(params)
    io = list(topologies(params).values())
    if exp.controller["name"] == EXTERNAL:  # the outside node, as docs/interface.md asks of it
        io.append(EXTERNAL_TOPOLOGY)
    if hosted:  # between hosted nodes messages go by a call: only the others subscribe over DDS
        outside = not hosts_recorder(hosted, lockstep)
        io = [topo for name, topo in topologies(params).items() if name == "recorder" and outside]
        io += [EXTERNAL_TOPOLOGY] if exp.controller["name"] == EXTERNAL else []
        for name, values in params.items():
            if name != "recorder" and "use_sim_time" in values:
                values["use_sim_time"] = False  # the host sets their clocks from the simulator's
    counts = subscriber_counts(io)
    if "estimator" in params and lockstep:
        params["estimator"]["lockstep_output_subscribers"] = counts.get(topics.STATE_ESTIMATE, 0)
        params["estimator"]["lockstep_aux_subscribers"] = counts.get(topics.VIBRATION_MODES, 0)
    for info in CONTROLLERS.values():
        if info.node in params and lockstep:
            (command,) = set(info.topology(params[info.node], False).publishes) & set(COMMAND_TOPICS)
            params[info.node]["lockstep_command_subscribers"] = counts.get(command, 0)
    published = NODES["simulator"].topology({}, False).publishes
    params["simulator"]["start_subscribers"] = [f"{t}={counts[t]}" for t in published if counts.get(t, 0) > 0]
    if lockstep:  # the simulator's reader must know every controller's writer before step 0
        publishers = publisher_counts(io)  # hosted: the outside controller's (a hosted one is known)
        params["simulator"]["lockstep_command_publishers"] = sum(publishers.get(t, 0) for t in COMMAND_TOPICS)
    if progress_json:
        params["simulator"]["progress_json"] = True
    _pin_inputs(params, namespace)
    # who may command: the hand-over's active controller, or the outside node (if named)
    external = exp.controller["name"] == EXTERNAL
    params["simulator"]["command_source"] = check_source(external_node) if external else HANDOFF
    check_parameters(params, exp.preset, lockstep)
    return params


#: the suite's own topics whose subscribers take them only from the suite's publishers
#: (``input_sources``, :mod:`flexlink_msgs_py.runtime.sources`); the references and the
#: command topics stay open (an outside sender; the command claim judges commands)
PINNED_TOPICS = (
    topics.JOINT_STATES,
    topics.STRAIN,
    topics.TRUE_STATE,
    topics.STATE_ESTIMATE,
    topics.VIBRATION_MODES,
    topics.CONTROLLER_HANDOFF,
    topics.RECORDER_STATUS,
)


def _pin_inputs(params: dict[str, dict[str, Any]], namespace: str) -> None:
    """Each node's ``input_sources``: for each of its :data:`PINNED_TOPICS`, the suite's
    nodes that publish it, by their full names in ``namespace``."""
    prefix = namespace.rstrip("/")
    topos = topologies(params)
    for name, values in params.items():
        if "input_sources" not in NODES[name].table:
            continue
        entries = [
            f"{topic}={prefix}/{source}"
            for topic in PINNED_TOPICS
            if topic in topos[name].subscribes
            for source, topo in topos.items()
            if topic in topo.publishes
        ]
        values["input_sources"] = entries or [""]


def lock(params: dict[str, dict[str, Any]]) -> None:
    """``launch.py --locked``: ``locked`` on every node that has it (all but the recorder)."""
    for name, values in params.items():
        if "locked" in NODES[name].table:
            values["locked"] = True


def policy(params: Mapping[str, Mapping[str, Any]], namespace: str = "/") -> str:
    """The suite's SROS2 policy (:func:`flexlink_control.suite.access_policy.policy_xml`): each
    node's topology, the controllers' lifecycle services, the resets."""
    own = {node: ("~/reset",) for node in ("simulator", "estimator") if node in params}
    managed = [c.node for c in CONTROLLERS.values() if c.node in params]
    return security.policy_xml(topologies(params), managed, own, namespace)


def load_warning(summary: Path) -> str | None:
    """What launch.py warns of when the simulator's run summary (its ``run_summary``
    file, JSON) says the integration diverged, or the run did not keep real time; None
    if neither (a lockstep run always keeps its time)."""
    try:
        values = json.loads(summary.read_text(encoding="utf-8"))
        if values.get("diverged"):
            at = values.get("diverged_at_s")
            when = values["sim_time_s"] if at in (None, "") else at  # a summary from before diverged_at_s
            return f"the integration diverged and stopped at t = {when} s: {values['diverged']}"
        if values.get("real_time_kept", True):
            return None
        steps, missed = int(values["steps"]), int(values["missed_periods"])
        rtf = float(values["real_time_factor"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return f"the simulator's run summary {summary} is unreadable: {exc}"
    share = 100.0 * missed / (steps + missed) if steps + missed else 0.0
    return (
        f"the run was not real time: {rtf:.2f}× real time, {missed} of {steps + missed} periods "
        f"missed ({share:.0f} %), {values.get('overloaded_windows', '?')} overloaded seconds; "
        "the host form (the default), fewer processes or a lower rate_hz keep up (docs/realtime.md)"
    )


#: what a suite counts on from an outside controller (``--controller external``): it
#: subscribes ``joint_states`` and publishes ``joint_command`` (docs/writing_a_controller.md)
EXTERNAL_TOPOLOGY = Topology((topics.JOINT_STATES,), (topics.JOINT_COMMAND,), False)


#: parameters every ROS node has besides its table
_ROS_OWN_PARAMETERS = frozenset({"use_sim_time"})


def check_parameters(params: Mapping[str, Mapping[str, Any]], preset: str, lockstep: bool) -> None:
    """Every node's values against its table, before anything starts (a node would refuse
    them at start: in one process with a traceback, as processes after the others began).

    Raises:
        ExperimentError: one line naming the node, the parameter and the rule.
    """
    robot = load_preset(preset)
    sizes = {"n": robot.n_links, "modes": robot.n_modes, "lockstep": int(lockstep)}
    for node, values in params.items():
        table = NODES[node].table
        info = NODES[node]
        for key in values:  # a typo'd gain would be ignored by the node, its default used
            if key not in table and key not in _ROS_OWN_PARAMETERS:
                close = difflib.get_close_matches(key, [p.name for p in table], n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else f" (see {info.module} --help)"
                raise ExperimentError(f"{node}: {key!r} is not a parameter of this node{hint}")
        try:
            valid = table.validate({k: v for k, v in values.items() if k in table}, sizes)
            if isinstance(info, ControllerInfo):  # and the plugin's own verdict on its gains
                plugins.get(info.name).gains(valid)
            problem = effort_beyond_limit(valid["max_effort"], robot) if "max_effort" in valid else None
            if problem is not None:  # the safety envelope against the arm
                raise ParameterError(f"parameter 'max_effort': {problem}")
        except ConfigurationError as exc:
            raise ExperimentError(f"{node}: {exc}") from None


def write_parameter_files(params: Mapping[str, Mapping[str, Any]], directory: Path) -> dict[str, Path]:
    """Each node's parameters as a ROS parameter file ``<directory>/<node>.yaml``, in start order."""
    directory.mkdir(parents=True, exist_ok=True)
    files = {}
    for node, values in params.items():
        files[node] = directory / f"{node}.yaml"
        files[node].write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(values)}}), encoding="utf-8")
    return files


def with_profile(env: Mapping[str, str], directory: Path) -> dict[str, str]:
    """``env`` with the suite's Fast DDS profile (:mod:`flexlink_msgs_py.runtime.fastdds`:
    its writers' heartbeat) written to ``directory``, unless ``env`` names a profile."""
    if env.get(fastdds.PROFILE_ENV):
        return dict(env)
    return {**env, fastdds.PROFILE_ENV: str(fastdds.write_profile(directory))}


def ros_arguments(node: str, file: Path, namespace: str = "/") -> list[str]:
    """The ``--ros-args`` of a node of the suite: its name, the namespace remaps, its file."""
    remaps = [arg for rule in namespace_remaps(namespace) for arg in ("-r", rule)]
    return ["--ros-args", "-r", f"__node:={node}", *remaps, "--params-file", str(file)]


def executable(node: str) -> tuple[str, str]:
    """(package, executable) of a node of the suite: what ``ros2 run`` takes, found among the
    installed console scripts (``<venv>/bin/<executable>`` in the pip venv)."""
    info = NODES[node]
    # a built-in controller has an executable of its own (ros2 run flexlink_control <law>)
    targets = [f"{info.module}:{info.name}"] if isinstance(info, ControllerInfo) else []
    targets.append(f"{info.module}:main")
    entries = {e.value: e.name for e in importlib.metadata.entry_points(group="console_scripts")}
    for target in targets:
        if target in entries:
            return info.module.split(".")[0], entries[target]
    raise LookupError(f"no console script runs {targets[-1]}; is the package installed?")


def command_lines(
    params: Mapping[str, Mapping[str, Any]],
    files: Mapping[str, Path],
    env: Mapping[str, str],
    namespace: str = "/",
) -> str:
    """How to run the suite by hand (``launch.py --print-params``): the environment, then one
    command per node in start order (the simulator last), for ``ros2 run`` and for the venv."""
    scripts = Path(sysconfig.get_path("scripts"))
    names = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", *TRANSPORT_ENV, fastdds.PROFILE_ENV)
    exports = " ".join(f"{k}={shlex.quote(env[k])}" for k in names if k in env)
    out = [
        "# Each command in its own terminal, in this order (consumers first, the simulator last),",
        "# with this environment in each. The run ends when the simulator exits; then stop the",
        "# others with Ctrl-C (the recorder closes its bag).",
        f"export {exports}" if exports else "# (no variables needed)",
        "",
        "# with a ROS 2 Kilted install and the workspace sourced:",
    ]
    runs = {node: executable(node) for node in params}
    args = {node: shlex.join(ros_arguments(node, files[node], namespace)) for node in params}
    out += [f"ros2 run {runs[n][0]} {runs[n][1]} {args[n]}" for n in params]
    out += ["", "# or from this pip venv, without a ROS 2 install:"]
    out += [f"{shlex.quote(str(scripts / runs[n][1]))} {args[n]}" for n in params]
    return "\n".join(out) + "\n"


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
    problem = check_priority(priority)
    if problem:
        return problem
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


def check_priority(priority: int) -> str | None:
    """Why ``priority`` is not a SCHED_FIFO priority here, or None."""
    low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    return None if low <= priority <= high else f"--sched-fifo must be in {low}..{high}"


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
            suite = ", ".join(n for n in NODES if n in params)
            raise ExperimentError(f"--only {part}: not part of this suite (it runs {suite})")
        chosen.update(nodes)
    return [n for n in NODES if n in chosen]


def run_processes(
    params: dict[str, dict[str, Any]],
    env: dict[str, str],
    sched: Scheduling = Scheduling(),
    namespace: str = "/",
    start: str = "fork",
) -> int:
    """Each node its own process, until the simulator is done (or, without a simulator,
    a signal: then the normal end); a node that dies stops the others (exit 1). ``start``:
    how each process starts (:mod:`flexlink_control.suite.node_processes`: forked from this
    process with every node's module imported once, or exec'd)."""
    if start not in node_processes.STARTS:
        raise ValueError(f"start must be one of {node_processes.STARTS}, not {start!r}")
    children: dict[str, node_processes.NodeProcess] = {}
    stop = {"signal": 0}
    # SIGINT too (unless ignored, as a shell without job control starts background jobs): a
    # flag, not KeyboardInterrupt, so a second Ctrl-C cannot break off stopping the children
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, lambda signum, _f: stop.update(signal=signum))
    partial = "simulator" not in params  # runs until a signal: its normal end

    def prepare() -> None:  # in the child, before exec
        _die_with_parent()
        sched.apply()

    with tempfile.TemporaryDirectory(prefix="flexlink_launch_") as tmp:
        env = with_profile(env, Path(tmp))
        try:
            files = write_parameter_files(params, Path(tmp))
            if start == "fork":  # every module before the first child: no child waits for an import
                for node in files:
                    importlib.import_module(NODES[node].module)
            for node, file in files.items():
                args = ros_arguments(node, file, namespace)
                children[node] = node_processes.start_node(start, NODES[node].module, args, env, prepare)
            while not stop["signal"]:
                sim_rc = children["simulator"].poll() if not partial else None
                dead = {
                    n: p.returncode for n, p in children.items() if n != "simulator" and p.poll() is not None
                }
                if dead:
                    text = ", ".join(f"{n} exited with {rc}" for n, rc in dead.items())
                    print(f"launch: {text}; stopping", file=sys.stderr)
                    return EXIT_NODE_FAILED
                if sim_rc is not None:
                    if sim_rc != 0:
                        print(f"launch: simulator exited with {sim_rc}; stopping", file=sys.stderr)
                        return EXIT_NODE_FAILED
                    drain(children.get("recorder"))
                    return _stop_all(children, expect_clean=True)
                time.sleep(0.05)
            print(f"launch: signal {stop['signal']}, stopping", file=sys.stderr)
            return _stop_all(children, expect_clean=True) if partial else 128 + stop["signal"]
        finally:
            _stop_all(children, expect_clean=False)


def drain(recorder: node_processes.NodeProcess | None, quiet_s: float = 0.5, limit_s: float = 10.0) -> None:
    """Let the recorder take what is still in flight: wait until its CPU time stops
    growing for ``quiet_s`` (at most ``limit_s``). A fixed 0.5 s lost the last ~90
    estimates of a split-host lockstep run under load: they come over the link from the
    other host's estimator, repaired by the reliable protocol, after the simulator ended."""
    time.sleep(quiet_s)
    if recorder is None:
        return
    deadline = time.monotonic() + limit_s
    last = proc_stats.cpu_seconds(recorder.pid)
    while last is not None and time.monotonic() < deadline:
        time.sleep(quiet_s)
        now = proc_stats.cpu_seconds(recorder.pid)
        if now is None or now - last < 0.01:  # idle: under 2 % of a CPU over the interval
            return
        last = now


def _stop_all(children: Mapping[str, node_processes.NodeProcess], expect_clean: bool) -> int:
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


def run_host(
    params: dict[str, dict[str, Any]],
    env: dict[str, str],
    fifo_priority: int,
    namespace: str = "/",
    max_speed: float = 0.0,
) -> int:
    """The suite in the real-time host (:class:`flexlink_control.suite.host.Host`): every
    node in this process, on one loop, but in real time the recorder: an observer, in a
    process of its own (as ``ros2 bag record``; :func:`hosts_recorder`). Until the
    simulator is done (0), a signal (128 + it), or that recorder dies (1). Prints the
    host's tick figures at the end."""
    from flexlink_control.suite.host import Host, HostError, host_launches

    lockstep = params["simulator"]["mode"] == "lockstep"
    record = hosts_recorder(True, lockstep) and "recorder" in params
    launches = host_launches(params, tuple(namespace_remaps(namespace)), record)
    outside = "recorder" in params and not record
    recording = subscriber_counts([topologies(params)["recorder"]]) if outside else {}
    host = Host(launches, lockstep, fifo_priority, max_speed, recording)  # a bag from step 0
    children: dict[str, subprocess.Popen[bytes]] = {}
    with tempfile.TemporaryDirectory(prefix="flexlink_launch_") as tmp:
        try:
            if "recorder" in params and not record:
                file = write_parameter_files({"recorder": params["recorder"]}, Path(tmp))["recorder"]
                cmd = [
                    sys.executable,
                    "-m",
                    NODES["recorder"].module,
                    *ros_arguments("recorder", file, namespace),
                ]
                children["recorder"] = subprocess.Popen(
                    cmd, env=env, start_new_session=True, preexec_fn=_die_with_parent
                )
            recorder = children.get("recorder")
            try:
                rc = host.run(should_stop=lambda: recorder is not None and recorder.poll() is not None)
            except HostError as exc:
                print(f"launch: {exc}", file=sys.stderr)
                return EXIT_CONFIG
            if host.stats is not None and host.stats.ticks:
                print(f"launch: host: {host.stats.text()}", flush=True)
                if params["simulator"].get("progress_json"):
                    print(progress.format_line(progress.HOST, host.status_values()), flush=True)
            if rc == 1:
                assert recorder is not None
                print(f"launch: recorder exited with {recorder.returncode}; stopping", file=sys.stderr)
                return EXIT_NODE_FAILED
            if rc == 0:
                drain(recorder)
                return _stop_all(children, expect_clean=True)
            return rc
        finally:
            _stop_all(children, expect_clean=False)
