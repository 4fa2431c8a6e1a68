"""The one ``main()`` of every flexlink node: build it, spin it, shut it down cleanly.

SIGINT and SIGTERM both end the spin loop, so every node closes what it holds (the
recorder its bag, the simulator its reliable streams) whether it is stopped from a
terminal or by a launcher. A configuration error (``errors``) is printed as one line and
exits 2; anything else is a real error and propagates (non-zero exit, traceback).
"""

from __future__ import annotations

import gc
import signal
import sys
from collections.abc import Callable
from types import FrameType
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

__all__ = ["freeze_heap", "run_node"]

N = TypeVar("N", bound=Node)

EXIT_CONFIG = 2


def freeze_heap() -> None:
    """Collect once, then move every object alive after start-up (modules, the model, the
    node) out of the cyclic collector's reach (``gc.freeze``): the periodic collections
    during the loop then walk only what the loop allocates, not the whole heap."""
    gc.collect()
    gc.freeze()


def run_node(
    make: Callable[[], N],
    program: str,
    errors: tuple[type[Exception], ...],
    *,
    args: list[str] | None = None,
    until: Callable[[N], bool] = lambda _node: False,
    before_destroy: Callable[[N], None] = lambda _node: None,
) -> int:
    """Run one node on an EventsExecutor (always spun with a timeout) until a signal,
    a ROS shutdown, or ``until(node)``. Returns the process exit code."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": 0}

    def request_stop(signum: int, _frame: FrameType | None) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        node = make()
    except errors as exc:
        print(f"{program}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_CONFIG
    freeze_heap()
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not stop["signal"] and not until(node):
            executor.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        before_destroy(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
