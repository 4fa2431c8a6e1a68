#!/usr/bin/env python3
"""The bare transport: the real-time chain of bench.py with empty callbacks.

    .venv/bin/python scripts/bare_chain.py --rate 1000 --duration 10 [--in-process]
    .venv/bin/python scripts/bare_chain.py --role source|estimator|controller ...

Three nodes shaped like the suite's (the same topics, message sizes, QoS, spin loop and
transport), doing nothing but passing the stamp on:

- ``source`` (the simulator's place): on absolute deadlines
  (:class:`~flexlink_msgs_py.runtime.deadlines.DeadlineTimer`) publishes ``joint_states`` (2
  joints, with effort) stamped with its clock, and times each ``joint_command`` by its
  stamp with the simulator's own :class:`~flexlink_sim.simulation.stepping.RealTimeStepping`;
- ``estimator``: raw ``joint_states`` in, a pre-encoded 6-coordinate ``state_estimate``
  with the same stamp out;
- ``controller``: raw ``state_estimate`` in, a pre-encoded ``joint_command`` (effort and
  the followed reference, as a controller sends it) with the same stamp out.

Without ``--role`` it runs all three, as processes (default) or in one process, and the
source prints the simulator's final JSON record (:mod:`flexlink_msgs_py.runtime.progress`): late
steps, missed periods and the exact command latency, what rclpy and Fast DDS allow on
this machine before any arithmetic. ``BARE_WORK_US=60`` makes each relay busy-wait that
long per message, to see what a hop's arithmetic costs the loop.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from flexlink_control.suite.wiring import TRANSPORT_ENV
from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import cdr
from flexlink_msgs_py.runtime import progress
from flexlink_msgs_py.runtime.deadlines import DeadlineTimer
from flexlink_msgs_py.runtime.runner import Spinner, freeze_heap
from flexlink_sim.simulation.stepping import RealTimeStepping

ROLES = ("source", "estimator", "controller")
WORK_S = float(os.environ.get("BARE_WORK_US", "0")) * 1e-6
_STAMP = slice(4, 12)  # the header stamp's bytes in a CDR JointState


class Source(Node):
    def __init__(self, rate_hz: float, duration_s: float):
        super().__init__("bare_source")
        self.dt = 1.0 / rate_hz
        self.steps = round(duration_s * rate_hz)
        self.stepping = RealTimeStepping(2, self.dt, command_timeout=1.0)
        self.encode = cdr.JointStateEncoder(names.joint_names(2), (True, True, True)).encode
        self.read = cdr.JointStateReader(names.joint_names(2), required=(False, False, True)).read
        self.pub = self.create_publisher(JointState, topics.JOINT_STATES, qos.state_qos(False))
        self.create_subscription(JointState, topics.JOINT_COMMAND, self.on_command, qos.COMMAND_QOS, raw=True)
        self.zero = np.zeros(2)
        self.published = 0
        self.done = False
        self.deadline_timers = [DeadlineTimer(self.dt, self.on_tick)]
        self.deadline_timers[0].start(time.monotonic())

    def on_command(self, data: bytes) -> None:
        sample = self.read(data)
        assert sample.effort is not None
        self.stepping.on_command(sample.effort, time.monotonic(), sample.stamp_ns)

    def on_tick(self) -> None:
        if self.done:
            return
        self.stepping.on_tick(time.monotonic())
        stamp = self.get_clock().now().nanoseconds
        self.pub.publish(self.encode(stamp, self.zero, self.zero, self.zero))
        self.stepping.on_published(time.monotonic(), stamp)
        self.published += 1
        if self.published > self.steps:
            self.done = True
            s = self.stepping
            record = {
                "node": "bare_source",
                "steps": self.published,
                "commanded_steps": s.commanded_steps,
                "late_commands": s.late_commands,
                "missed_periods": s.missed_periods,
                "watchdog_trips": s.watchdog_trips,
                **{f"command_latency_{k}": v for k, v in s.latency.summary_us().items()},
            }
            print(progress.format_line(progress.DONE, record), flush=True)


class Relay(Node):
    """``in_topic`` in (raw), a fixed message with the same stamp out."""

    def __init__(self, name: str, in_topic: str, out_topic: str, out: bytes, command: bool):
        super().__init__(name)
        self.template = bytearray(out)
        profile = qos.COMMAND_QOS if command else qos.state_qos(False)
        self.pub = self.create_publisher(JointState, out_topic, profile)
        self.create_subscription(JointState, in_topic, self.on_message, qos.state_qos(False), raw=True)

    def on_message(self, data: bytes) -> None:
        if WORK_S:
            end = time.perf_counter() + WORK_S
            while time.perf_counter() < end:
                pass
        self.template[_STAMP] = data[_STAMP]
        self.pub.publish(bytes(self.template))


def make(role: str, rate_hz: float, duration_s: float) -> Node:
    if role == "source":
        return Source(rate_hz, duration_s)
    if role == "estimator":
        coordinates = names.coordinate_names([2, 2])
        out = cdr.JointStateEncoder(coordinates).encode(0, np.zeros(6), np.zeros(6))
        return Relay("bare_estimator", topics.JOINT_STATES, topics.STATE_ESTIMATE, out, command=False)
    out = cdr.JointStateEncoder(names.joint_names(2), (True, True, True)).encode(0, *np.zeros((3, 2)))
    return Relay("bare_controller", topics.STATE_ESTIMATE, topics.JOINT_COMMAND, out, command=True)


def spin(nodes: list[Node], until_s: float) -> None:
    spinner = Spinner()
    for node in nodes:
        spinner.add_node(node)
    freeze_heap()
    source = next((n for n in nodes if isinstance(n, Source)), None)
    try:
        while time.monotonic() < until_s and not (source is not None and source.done):
            spinner.spin_once(0.05)
    except ExternalShutdownException:
        pass  # SIGTERM from the chain's parent: a relay's normal end
    finally:
        spinner.shutdown()
        for node in nodes:
            node.destroy_node()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="source rate [Hz]")
    parser.add_argument("--duration", type=float, default=10.0, help="source run time [s]")
    parser.add_argument("--role", choices=ROLES, help="run one node (default: the whole chain)")
    parser.add_argument("--in-process", action="store_true", help="the whole chain in this process")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID")
    args = parser.parse_args(argv)
    if not (args.rate > 0 and args.duration > 0):
        parser.error("--rate and --duration must be > 0")
    os.environ.update(TRANSPORT_ENV)
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if args.role is None and not args.in_process:
        return _processes(args)
    rclpy.init()
    try:
        roles = [args.role] if args.role else list(ROLES)
        nodes = [make(r, args.rate, args.duration) for r in roles[::-1]]  # consumers first
        if "source" in roles:  # start once the relays are matched, as the suite does
            source = nodes[-1]
            assert isinstance(source, Source)
            _wait_for_chain(source, nodes)
        end = time.monotonic() + args.duration + (30.0 if args.role != "source" else 20.0)
        spin(nodes, end)
    finally:
        rclpy.try_shutdown()
    return 0


def _wait_for_chain(source: Source, nodes: list[Node]) -> None:
    """Hold the first deadline until the source's publisher and reader are matched."""
    spinner = Spinner()
    for node in nodes:
        if node is not source:
            spinner.add_node(node)
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        if source.pub.get_subscription_count() >= 1 and source.count_publishers(topics.JOINT_COMMAND) >= 1:
            break
        spinner.spin_once(0.05)
    for node in nodes:
        if node is not source:
            spinner.executor.remove_node(node)
    source.deadline_timers[0].start(time.monotonic())


def _processes(args: argparse.Namespace) -> int:
    cmd = [
        sys.executable,
        "-m",
        "flexlink_control.cli.bare_chain",
        "--rate",
        str(args.rate),
        "--duration",
        str(args.duration),
    ]
    if args.domain_id is not None:
        cmd += ["--domain-id", str(args.domain_id)]
    env = {**os.environ, **TRANSPORT_ENV}
    relays = [subprocess.Popen([*cmd, "--role", r], env=env) for r in ("controller", "estimator")]
    try:
        source = subprocess.run([*cmd, "--role", "source"], env=env, check=False)
        return source.returncode
    finally:
        for proc in relays:
            proc.terminate()
        for proc in relays:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


if __name__ == "__main__":
    sys.exit(main())
