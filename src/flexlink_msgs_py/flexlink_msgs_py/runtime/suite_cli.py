"""The command-line options every tool that talks to a running suite shares (pure: no
ROS import): ``--namespace``, ``--domain-id``, ``--timeout``, ``--network``."""

from __future__ import annotations

import argparse
import os

__all__ = ["add_suite_arguments", "apply_suite_arguments"]


def add_suite_arguments(parser: argparse.ArgumentParser, timeout_help: str) -> None:
    """Add the options; ``timeout_help`` says what ``--timeout`` waits for."""
    parser.add_argument("--namespace", default="/", help="the suite's namespace (default /)")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of the suite (0-232)")
    parser.add_argument("--timeout", type=float, default=10.0, help=timeout_help)
    parser.add_argument("--network", action="store_true", help="discover beyond localhost")


def apply_suite_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Check them (a bad one is ``parser.error``, exit 2) and set the environment rclpy
    reads: ``ROS_DOMAIN_ID``, and discovery on this host only unless ``--network``."""
    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            parser.error("--domain-id must be in 0..232")
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    if not args.network:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if not args.timeout > 0:
        parser.error("--timeout must be > 0")
