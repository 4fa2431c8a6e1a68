#!/usr/bin/env python3
"""Send a joint trajectory to the controllers of a running flexlink suite
(``joint_reference``, trajectory_msgs/JointTrajectory), as one would send it to
ros2_control's joint_trajectory_controller.

    scripts/send_trajectory.py --to 0.5,-0.3 --duration 2          # rest to rest, quintic
    scripts/send_trajectory.py --point 1:0.2,0.1 --point 3:0.5,-0.3  # waypoints, linear
    scripts/send_trajectory.py --point 1:0.2,0.1:0.1,0 --point 2:0.4,0:0,0   # with rates: cubic

``--to P --duration T`` sends one point at T with zero velocity and acceleration: the
controller moves from the reference it follows (at rest) along the quintic that reaches
P at rest. Each controller interpolates (flexlink_control.reference.trajectory) and replaces what
it followed from the trajectory's start: now (header stamp 0, the default), or
``--start-in S`` seconds later on the suite's clock: the stamps of its ``joint_states``
(sim time in lockstep, wall time in real time), read here before sending.
A trajectory a controller cannot follow is refused whole with a WARN on /diagnostics
that says why, and the current motion goes on.

Delivery is confirmed, never assumed: the script learns the suite's controllers from
their ``controller_handoff`` statuses, waits until each one's ``joint_reference``
reader is matched (a recorder's reader is not a controller) and its /diagnostics are
heard, sends once, and waits for every controller's verdict on /diagnostics
("accepted joint_reference: …" or "rejected joint_reference: <why>").

Exit status: 0 accepted by every controller; 1 refused by one (its reason is printed),
no controller within ``--timeout``, or no verdict within it; 2 a usage error.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from flexlink_msgs_py import names, qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_msgs_py.errors import ConversionError
from flexlink_msgs_py.runtime.suite_cli import add_suite_arguments, apply_suite_arguments


def numbers(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def parse_point(text: str) -> tuple[float, list[float], list[float] | None]:
    """``T:P1,P2[:V1,V2]`` → (time, positions, velocities or None)."""
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ValueError(f"a point is T:P1,P2[:V1,V2], got {text!r}")
    return float(parts[0]), numbers(parts[1]), numbers(parts[2]) if len(parts) == 3 else None


Rows = list[list[float]]


def build(
    args: argparse.Namespace, parser: argparse.ArgumentParser
) -> tuple[list[float], Rows, Rows | None, Rows | None]:
    try:
        if args.to is not None:
            if args.point or args.duration is None:
                parser.error("--to needs --duration and no --point")
            target = numbers(args.to)
            zero = [[0.0] * len(target)]
            return [args.duration], [target], zero, zero
        if not args.point:
            parser.error("give --to and --duration, or --point (repeated)")
        points = [parse_point(p) for p in args.point]
    except ValueError as exc:
        parser.error(str(exc))
    rates = [v for _, _, v in points]
    if any(v is None for v in rates) and any(v is not None for v in rates):
        parser.error("give velocities on every point or on none")
    velocities = None if rates[0] is None else [v for v in rates if v is not None]
    return [t for t, _, _ in points], [p for _, p, _ in points], velocities, None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--to", metavar="P1,P2", help="rest-to-rest target [rad], with --duration")
    parser.add_argument("--duration", type=float, help="time of the rest-to-rest move [s]")
    parser.add_argument("--point", action="append", default=[], metavar="T:P1,P2[:V1,V2]", help="a waypoint")
    parser.add_argument(
        "--start-in", type=float, default=0.0, help="start this many seconds from now (0: on receipt)"
    )
    add_suite_arguments(parser, "seconds to wait for a controller")
    args = parser.parse_args(argv)
    apply_suite_arguments(parser, args)
    if not args.start_in >= 0:
        parser.error("--start-in must be >= 0")
    times, positions, velocities, accelerations = build(args, parser)
    n = len(positions[0])
    if any(len(p) != n for p in positions) or (
        velocities is not None and any(len(v) != n for v in velocities)
    ):
        parser.error("every point needs the same number of joints")
    rclpy.init()
    node = Node("send_trajectory", namespace=args.namespace)
    try:
        return Sender(node, args.namespace).send(args, parser, n, times, positions, velocities, accelerations)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


ACCEPTED, REJECTED = "accepted joint_reference", "rejected joint_reference"


class Sender:
    """What send_trajectory listens to: the controllers' hand-over statuses, their
    /diagnostics, and (for ``--start-in``) the suite's clock in its joint_states stamps."""

    def __init__(self, node: Node, namespace: str) -> None:
        self.node = node
        self.controllers: set[str] = set()  # fully qualified names, from controller_handoff
        self.heard: set[str] = set()  # nodes whose /diagnostics reached us
        self.verdicts: dict[str, str] = {}  # node → its verdict message, once sending
        self.sending = False
        self.clock_ns: int | None = None  # the newest joint_states stamp
        self.publisher = node.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
        diagnostics = topics.DIAGNOSTICS if namespace == "/" else namespace.rstrip("/") + topics.DIAGNOSTICS
        node.create_subscription(
            DiagnosticStatus, topics.CONTROLLER_HANDOFF, self.on_handoff, qos.HANDOFF_QOS
        )
        # keep all: the verdict is one status among every node's; a shallow history lost
        # it under the others while this waited (a test's 5th of 10 sends)
        node.create_subscription(DiagnosticArray, diagnostics, self.on_diagnostics, qos.LOCKSTEP_QOS)
        node.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states, qos.SENSOR_QOS)

    def on_handoff(self, msg: DiagnosticStatus) -> None:
        with contextlib.suppress(ConversionError):  # not a controller's status: nothing to wait for
            self.controllers.add(convert.read_controller_status(msg).name)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.heard.add(status.name)
            if self.sending and status.message.startswith((ACCEPTED, REJECTED)):
                self.verdicts.setdefault(status.name, status.message)

    def on_joint_states(self, msg: JointState) -> None:
        self.clock_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def readers(self) -> set[str]:
        """The nodes whose joint_reference readers the graph shows."""
        infos = self.node.get_subscriptions_info_by_topic(self.publisher.topic_name)
        return {f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos}

    def status_publishers(self) -> set[str]:
        """The nodes whose controller_handoff writers the graph shows: the controllers."""
        topic = self.node.resolve_topic_name(topics.CONTROLLER_HANDOFF)
        infos = self.node.get_publishers_info_by_topic(topic)
        return {f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos}

    def ready(self, need_clock: bool) -> bool:
        """Every controller known reads joint_reference, every reader is matched, every
        controller's /diagnostics are heard, and every reader that the graph shows writing
        controller_handoff (a controller) has had its status heard: a standby's latched
        status can come after the active one's (a CI run sent to the active controller
        alone)."""
        if not self.controllers or (need_clock and self.clock_ns is None):
            return False
        readers = self.readers()
        matched = self.publisher.get_subscription_count() >= len(readers)
        unheard = (readers & self.status_publishers()) - self.controllers
        return self.controllers <= readers and matched and self.controllers <= self.heard and not unheard

    def spin_until(self, done: Any, deadline: float) -> bool:
        while not done():
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(self.node, timeout_sec=0.05)
        return True

    def send(
        self,
        args: argparse.Namespace,
        parser: argparse.ArgumentParser,
        n: int,
        times: list[float],
        positions: Rows,
        velocities: Rows | None,
        accelerations: Rows | None,
    ) -> int:
        deadline = time.monotonic() + args.timeout
        need_clock = args.start_in > 0
        if not self.spin_until(lambda: self.ready(need_clock), deadline):
            what = sorted(self.controllers - self.readers()) or sorted(self.controllers - self.heard)
            if not self.controllers:
                problem = f"no controller of the suite (none on {topics.CONTROLLER_HANDOFF})"
            elif need_clock and self.clock_ns is None:
                problem = f"no {topics.JOINT_STATES}: the suite's clock for --start-in is unknown"
            else:
                problem = f"{', '.join(what) or 'a controller'} not ready on {self.publisher.topic_name}"
            print(f"send_trajectory: {problem} within {args.timeout:g} s", file=sys.stderr)
            return 1
        stamp = 0 if not need_clock else (self.clock_ns or 0) + round(args.start_in * 1e9)
        try:
            msg = convert.joint_trajectory(
                names.joint_names(n), stamp, times, positions, velocities, accelerations
            )
        except ConversionError as exc:
            parser.error(str(exc))
        controllers = sorted(self.controllers)
        self.sending = True
        self.publisher.publish(msg)  # the verdicts are the acknowledgement: spin for them
        answered = self.spin_until(lambda: set(controllers) <= set(self.verdicts), deadline + args.timeout)
        refused = {c: v for c, v in self.verdicts.items() if v.startswith(REJECTED)}
        for c, verdict in sorted(refused.items()):
            print(
                f"send_trajectory: {c} refused it: {verdict.removeprefix(REJECTED + ': ')}", file=sys.stderr
            )
        if not answered:
            silent = [c for c in controllers if c not in self.verdicts]
            print(
                f"send_trajectory: no verdict from {', '.join(silent)} within {args.timeout:g} s",
                file=sys.stderr,
            )
        if refused or not answered:
            return 1
        start = "on receipt" if stamp == 0 else f"at t = {stamp * 1e-9:.3f} s"
        print(
            f"send_trajectory: {len(times)} points over {times[-1]:g} s, starting {start}, "
            f"accepted by {', '.join(controllers)}",
            flush=True,
        )
        return 0


if __name__ == "__main__":
    sys.exit(main())
