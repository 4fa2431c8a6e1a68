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
``--start-in S`` seconds later on the suite's clock (ROS time; sim time in lockstep).
A trajectory a controller cannot follow is refused whole with a WARN on /diagnostics
that says why, and the current motion goes on.

Exit status: 0 sent and acknowledged by every matched controller, 1 no controller
subscribed within ``--timeout``, 2 a usage error.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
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
        publisher = node.create_publisher(JointTrajectory, topics.JOINT_REFERENCE, qos.COMMAND_QOS)
        deadline = node.get_clock().now().nanoseconds + int(args.timeout * 1e9)
        while publisher.get_subscription_count() == 0:
            if node.get_clock().now().nanoseconds > deadline:
                print(f"send_trajectory: no controller subscribes {publisher.topic_name}", file=sys.stderr)
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        stamp = 0 if args.start_in == 0 else node.get_clock().now().nanoseconds + round(args.start_in * 1e9)
        try:
            msg = convert.joint_trajectory(
                names.joint_names(n), stamp, times, positions, velocities, accelerations
            )
        except ConversionError as exc:
            parser.error(str(exc))
        publisher.publish(msg)
        if not publisher.wait_for_all_acked(Duration(seconds=args.timeout)):
            print("send_trajectory: not every subscriber acknowledged the trajectory", file=sys.stderr)
            return 1
        count = publisher.get_subscription_count()
        print(
            f"send_trajectory: sent {len(times)} points over {times[-1]:g} s to {count} subscriber(s)",
            flush=True,
        )
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
