"""What the test adversaries (intruder.py, spoofer.py) share: spin one node until SIGINT,
then say what it did on stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node


def spin_until_stopped(node: Node, report: Callable[[], str]) -> int:
    """Spin ``node`` (rclpy initialised) until SIGINT or shutdown; print ``report()``."""
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(report(), file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
