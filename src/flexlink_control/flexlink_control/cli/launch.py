#!/usr/bin/env python3
"""Start a flexlink suite from an experiment file: simulator, estimator, controllers, recorder.

    scripts/launch.py experiments/seed_5_2_5_1_inverse_dynamics.yaml --lockstep --duration 10 --bag DIR

The experiment's ``controller`` is loaded active; those under ``standby`` (and
``--standby NAME ...``) are loaded configured but inactive, following the state, so
``scripts/switch_controller.py --to NAME`` can swap them in while the suite runs.

Two forms (docs/realtime.md). ``--form host`` (the default) is the real-time host: the
simulator, the estimator and the controllers in one process on one loop per period
(measure, estimate, control, apply), the recorder beside it in a process of its own;
every topic goes out as ever. ``--form processes`` runs each node as its own process,
over DDS: what a suite split across hosts (``--only``, which implies it) or a node run on
its own needs. Its nodes are forked from the launcher, which has imported their modules
once (``--start exec``: a new interpreter per node, as ``ros2 run``). Discovery is
limited to this host unless ``--network``.
``--namespace /arm1`` puts every node and topic of the suite under ``/arm1``, ``/clock``
and ``/diagnostics`` included, so suites in one domain do not hear each other.

``--only`` starts part of the suite, for a suite split across hosts (the simulator and
recorder on the robot computer, the estimator and controllers on a control PC, each
side with ``--network`` and the same domain; docs/reliability.md). Give both sides the
same options, ``--bag`` included: each side counts the subscribers of the whole suite
(the controllers wait for the recorder's readers too), and only the side that runs the
recorder writes the bag. The part without the
simulator runs until Ctrl-C or SIGTERM, which is then its normal end (exit 0). The
run ends when the simulator has simulated ``duration`` seconds: the recorder gets a
moment to drain, then every node is stopped with SIGINT, and the bag is closed. Ctrl-C
(or SIGTERM) stops every child and closes the bag. If a node dies, the others are
stopped and the exit status is non-zero. No child outlives the launcher: each one gets
SIGTERM if the launcher itself is killed.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from flexlink_control.suite import node_processes, wiring
from flexlink_control.suite.experiment import EXTERNAL, ExperimentError, load_experiment, with_overrides
from flexlink_control.suite.host import DEFAULT_FIFO_PRIORITY, PROFILE_ENV
from flexlink_control.suite.registry import CONTROLLERS
from flexlink_msgs_py import topics
from flexlink_msgs_py.errors import EXIT_CONFIG, ConfigurationError
from flexlink_msgs_py.runtime.namespaces import check_namespace

#: the suite's forms: the real-time host, or a process per node
FORMS = ("host", "processes")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("experiment", type=Path, help="experiment YAML (see experiments/)")
    parser.add_argument("--lockstep", action="store_true", help="lockstep timing (default: real time)")
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides the experiment)")
    parser.add_argument("--bag", type=Path, help="record a rosbag2 into this new directory")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage")
    parser.add_argument(
        "--form",
        choices=FORMS,
        help="host: one process, one loop per period (default); processes: each node its own "
        "process over DDS (the default with --only)",
    )
    parser.add_argument(
        "--start",
        choices=node_processes.STARTS,
        default="fork",
        help="--form processes: fork each node from the launcher, every node's module imported "
        "once (default; a new interpreter when the launcher has a thread), or exec a new "
        "interpreter per node (python -m MODULE, as ros2 run does)",
    )
    known = ", ".join(sorted(CONTROLLERS))
    parser.add_argument(
        "--controller",
        metavar="NAME",
        help=f"the controller active at start (default: the experiment's); a registered plugin: {known}; "
        "or external: a node of your own commands the arm (none is started for it)",
    )
    parser.add_argument(
        "--external-node",
        default="",
        metavar="/NS/NODE",
        help="with --controller external: the only node whose commands the simulator applies, by "
        "its full name (default: the first node that commands)",
    )
    parser.add_argument(
        "--standby",
        nargs="+",
        default=[],
        metavar="NAME",
        help="controllers loaded inactive, ready for scripts/switch_controller.py",
    )
    parser.add_argument(
        "--state-source", choices=sorted(topics.STATE_SOURCES), help="override the state source"
    )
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
        choices=wiring.PARTS,
        metavar="PART",
        help="start only these parts of the suite, for a suite split across hosts: simulator, "
        "recorder, estimator, controllers or a controller's name (with --network); give every "
        "side the same options, --bag included (only the recorder's side writes it)",
    )
    parser.add_argument("--network", action="store_true", help="discover beyond localhost")
    parser.add_argument(
        "--sched-fifo",
        type=int,
        metavar="PRIO",
        default=None,
        help="SCHED_FIFO priority (1-99, 0: off). The host's loop thread asks for "
        f"{DEFAULT_FIFO_PRIORITY} in real time by default and runs without it, saying so, if "
        "refused; --form processes runs every node under it (off by default; refused: exit 2)",
    )
    parser.add_argument(
        "--print-params",
        type=Path,
        metavar="DIR",
        help="write each node's parameter file into DIR, print the commands that run the same "
        "suite by hand (ros2 run, or the venv's scripts) and exit without starting anything",
    )
    parser.add_argument(
        "--print-policy",
        type=Path,
        metavar="FILE",
        help="write the suite's SROS2 access-control policy (who may publish and subscribe "
        "what, docs/security.md) into FILE and exit without starting anything",
    )
    parser.add_argument(
        "--lockstep-speed",
        type=float,
        default=0.0,
        metavar="X",
        help="lockstep in the host: at most X simulated seconds per wall second (1: watch it "
        "in real time; default: as fast as it goes)",
    )
    parser.add_argument(
        "--locked",
        action="store_true",
        help="a run nobody may steer: every node's parameters read-only, and no switch, "
        "lifecycle transition or ~/reset taken once it has started (docs/security.md)",
    )
    parser.add_argument(
        "--progress-json",
        action="store_true",
        help="the simulator prints its progress as JSON lines (flexlink_msgs_py.runtime.progress), "
        "for scripts",
    )
    args = parser.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        parser.error("--duration must be > 0")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    if args.external_node and args.controller != EXTERNAL:
        parser.error("--external-node goes with --controller external")
    if args.only and args.form == "host":
        parser.error("--only splits a suite across hosts: it runs --form processes")
    args.form = args.form or ("processes" if args.only else "host")
    if args.lockstep_speed:
        if not (args.lockstep_speed > 0 and math.isfinite(args.lockstep_speed)):
            parser.error("--lockstep-speed must be a finite number > 0")
        if not args.lockstep or args.form != "host":
            parser.error(
                "--lockstep-speed paces the host's lockstep: it goes with --lockstep and --form host"
            )
    return args


def environment(domain_id: int | None, network: bool) -> dict[str, str]:
    """The children's environment: UDP transport unless set, the domain, the discovery range."""
    env = dict(os.environ)
    env.update({k: v for k, v in wiring.TRANSPORT_ENV.items() if k not in os.environ})
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if not network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        printing = args.print_params is not None or args.print_policy is not None  # by hand: processes
        hosted = args.form == "host" and not printing
        strict_fifo = 0 if hosted else (args.sched_fifo or 0)  # the host asks, and goes on if refused
        problem = wiring.check_scheduling(strict_fifo) or check_namespace(args.namespace)
        if hosted and args.sched_fifo:  # the host asks, and goes on if refused: the range is checked here
            problem = problem or wiring.check_priority(args.sched_fifo)
        if hosted and os.environ.get(PROFILE_ENV):
            problem = (
                f"{PROFILE_ENV} is set: the real-time host needs its own Fast DDS profile (its "
                "process ignores its own endpoints); unset it, or use --form processes"
            )
        if problem:
            raise ExperimentError(problem)
        exp = with_overrides(
            load_experiment(args.experiment),
            duration=args.duration,
            controller=args.controller,
            standby=args.standby,
            state_source=args.state_source,
        )
        params = wiring.node_parameters(
            exp,
            args.lockstep,
            args.bag,
            args.storage,
            args.namespace,
            progress_json=args.progress_json,
            external_node=args.external_node,
            hosted=hosted,
        )
        if args.locked:
            wiring.lock(params)
        if args.only:  # the counts stay the whole suite's: a side without the recorder counts its readers
            params = {n: params[n] for n in wiring.select_nodes(params, args.only)}
        if "recorder" in params and args.bag is not None and args.bag.exists():
            raise ExperimentError(f"--bag {args.bag} exists already; give a new directory")
        # the recorder says when its readers have matched (wait_for_recorder), the suite's
        # own readers get a step re-sent (lockstep_resend_s); an outside controller says
        # nothing: for its readers' side of discovery the simulator waits a while
        if args.lockstep and exp.controller["name"] == EXTERNAL and "simulator" in params:
            params["simulator"]["lockstep_settle_s"] = wiring.LOCKSTEP_SETTLE_S
    except ConfigurationError as exc:
        print(f"launch: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    env = environment(args.domain_id, args.network)
    if args.print_policy is not None:
        args.print_policy.write_text(wiring.policy(params, args.namespace), encoding="utf-8")
        print(f"launch: wrote {args.print_policy}")
        return 0
    if args.print_params is not None:
        files = wiring.write_parameter_files(params, args.print_params.resolve())
        env = wiring.with_profile(env, args.print_params.resolve())
        print(wiring.command_lines(params, files, env, args.namespace), end="")
        return 0
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "FASTDDS_"))})
    mode = "lockstep" if args.lockstep else "real time"
    form = "in the real-time host (one process, one loop)" if hosted else "as separate processes"
    print(
        f"launch: {exp.name} ({exp.preset}, {exp.controller['name']}"
        + "".join(f", {c['name']} standby" for c in exp.standby)
        + f", {mode}, {exp.duration:g} s) {form}"
        + (f" in {args.namespace}" if args.namespace != "/" else "")
        + (f"; only {', '.join(params)}" if args.only else ""),
        flush=True,
    )
    sched = wiring.Scheduling(strict_fifo)
    fifo = DEFAULT_FIFO_PRIORITY if args.sched_fifo is None else args.sched_fifo
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="flexlink_run_") as tmp:
        summary = Path(tmp) / "summary.json"
        if "simulator" in params:
            params["simulator"]["run_summary"] = str(summary)
        if hosted:
            rc = wiring.run_host(params, env, fifo, args.namespace, args.lockstep_speed)
        else:
            rc = wiring.run_processes(params, env, sched, args.namespace, args.start)
        warning = wiring.load_warning(summary) if rc == 0 and summary.exists() else None
    wall = time.monotonic() - start
    if rc == 0:
        where = f"; bag: {args.bag}" if "recorder" in params else ""
        if "simulator" in params:
            print(
                f"launch: done in {wall:.1f} s wall ({exp.duration / wall:.2f}× real time){where}", flush=True
            )
        else:
            print(f"launch: stopped after {wall:.1f} s wall{where}", flush=True)
    if warning:
        print(f"launch: WARNING: {warning}", file=sys.stderr, flush=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
