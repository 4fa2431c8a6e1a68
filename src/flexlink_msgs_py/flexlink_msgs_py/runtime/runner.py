"""The one ``main()`` of every flexlink node: build it, spin it, shut it down cleanly.

SIGINT and SIGTERM both end the spin loop, so every node closes what it holds (the
recorder its bag, the simulator its reliable streams) whether it is stopped from a
terminal or by a launcher. A configuration error
(:class:`~flexlink_msgs_py.errors.ConfigurationError`: a parameter, a preset) is printed
as one line and exits 2; anything else is a real error and propagates (non-zero exit,
traceback).

Every spin loop (a node's ``main()``, the real-time host, the integration tests' harness)
goes through :class:`Spinner`, which also runs the nodes' deadline timers
(:class:`~flexlink_msgs_py.runtime.deadlines.DeadlineTimer`, a node's ``deadline_timers``).
"""

from __future__ import annotations

import gc
import signal
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import FrameType
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from flexlink_msgs_py.errors import EXIT_CONFIG, ConfigurationError
from flexlink_msgs_py.parameters.table import ParamTable, help_text
from flexlink_msgs_py.runtime.deadlines import DeadlineTimer

__all__ = ["NodeLaunch", "Spinner", "freeze_heap", "run_node"]

N = TypeVar("N", bound=Node)


def freeze_heap() -> None:
    """Collect once, then move every object alive after start-up (modules, the model, the
    node) out of the cyclic collector's reach (``gc.freeze``): the periodic collections
    during the loop then walk only what the loop allocates, not the whole heap."""
    gc.collect()
    gc.freeze()


class Spinner:
    """An EventsExecutor, always spun with a timeout, that also calls the deadline timers
    of its nodes (each node's ``deadline_timers`` list, if it has one) on time: it waits
    in the executor only until the next deadline."""

    def __init__(self, context: Context | None = None) -> None:
        self.executor = EventsExecutor(context=context)
        self.timers: list[DeadlineTimer] = []

    def add_node(self, node: Node) -> None:
        self.executor.add_node(node)
        self.timers.extend(getattr(node, "deadline_timers", ()))

    def remove_node(self, node: Node) -> None:
        self.executor.remove_node(node)
        mine = set(map(id, getattr(node, "deadline_timers", ())))
        self.timers = [t for t in self.timers if id(t) not in mine]

    def spin_once(self, timeout_s: float) -> None:
        """Handle one event, or wait up to ``timeout_s`` (less if a deadline comes first);
        then run the timers that are due."""
        wait = timeout_s
        if self.timers:
            now = time.monotonic()
            for timer in self.timers:
                left = timer.wait_s(now)
                if left is not None and left < wait:
                    wait = left
        self.executor.spin_once(timeout_sec=wait)
        if self.timers:
            now = time.monotonic()
            for timer in self.timers:
                timer.run_due(now)

    def shutdown(self) -> None:
        self.executor.shutdown()


def run_node(
    make: Callable[[], N],
    program: str,
    *,
    args: list[str] | None = None,
    until: Callable[[N], bool] = lambda _node: False,
    before_destroy: Callable[[N], None] = lambda _node: None,
    table: ParamTable | None = None,
) -> int:
    """Run one node on an EventsExecutor (always spun with a timeout) until a signal,
    a ROS shutdown, or ``until(node)``. Returns the process exit code.

    The command line is ROS's (``--ros-args …``). Before it, ``--help`` (``-h``) prints
    the node's parameter ``table`` and exits 0; any other argument is refused with one
    line and exit 2 (ROS would ignore it)."""
    argv = list(sys.argv if args is None else args)
    own = argv[1 : argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "--help" in own or "-h" in own:
        if table is not None:
            print(help_text(program, table), end="")
        else:
            print(f"usage: {program} [--help] [--ros-args ...]")
        return 0
    if own:
        print(
            f"{program}: unknown argument {own[0]!r}: parameters go after --ros-args "
            f"(-p NAME:=VALUE or --params-file FILE); --help lists them",
            file=sys.stderr,
        )
        return EXIT_CONFIG
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": 0}

    def request_stop(signum: int, _frame: FrameType | None) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        node = make()
    except ConfigurationError as exc:
        print(f"{program}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_CONFIG
    freeze_heap()
    executor = Spinner()
    executor.add_node(node)
    try:
        while rclpy.ok() and not stop["signal"] and not until(node):
            executor.spin_once(0.05)
    except ExternalShutdownException:
        pass
    finally:
        before_destroy(node)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


@dataclass(frozen=True)
class NodeLaunch:
    """One node of the real-time host: its class (``module``, ``cls``), node name,
    parameter overrides and remap rules."""

    name: str
    module: str
    cls: str
    parameters: Mapping[str, Any]
    remaps: tuple[str, ...] = ()
