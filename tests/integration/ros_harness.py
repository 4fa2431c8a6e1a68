"""In-process ROS 2 harness: every test gets its own context and DDS domain.

Nodes are real rclpy nodes spun by the nodes' own spin loop
(:class:`flexlink_msgs_py.runtime.runner.Spinner`: an EventsExecutor, always with a timeout,
see ../shared/ROS2_NOTES.md, that also runs the nodes' deadline timers); waits are on
conditions with a deadline, never fixed sleeps.
As in a node process (``flexlink_msgs_py.runtime.runner.freeze_heap``), what exists once a node
is built is moved out of the cyclic collector's reach: late in a full pytest run the heap
holds every earlier test's modules and reports, and one full collection paused the
executor for ~60 ms inside a real-time test (its 5 ms latency bound failed in two of
three full CI runs, never alone).
"""

from __future__ import annotations

import gc
import itertools
import os
import time
from collections.abc import Callable
from functools import partial

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from flexlink_msgs_py.runtime import fastdds
from flexlink_msgs_py.runtime.runner import Spinner

__all__ = ["DISCOVERY_TIMEOUT", "RosHarness", "fresh_domain_id"]

_domains = itertools.count()
DISCOVERY_TIMEOUT = 10.0
#: the domain ids tests take (0 is the user's default; 201-232 the studies' own range)
_FIRST, _LAST = 1, 200
#: an id is handed out again only this long [s] after it last was: a participant that
#: died without saying goodbye (a SIGKILLed node) stays in its domain's graph for its
#: lease (Fast DDS: 20 s), and a CI run's switch found such a ghost controller of an
#: earlier test in a domain reused seconds later ("/energy_controller/get_state: no answer")
REUSE_AFTER_S = 30.0
_handed: dict[int, float] = {}  # id → when it was last handed out (this process's monotonic clock)


def fresh_domain_id(span: int = 1) -> int:
    """The first of ``span`` consecutive domain ids no other test of this run uses now.

    Each pytest-xdist worker (``PYTEST_XDIST_WORKER=gwN``) owns a slice of the ids, so
    parallel workers never meet; within a slice the ids are taken in turn (offset by the
    PID, for separate pytest runs on one machine), skipping any handed out less than
    :data:`REUSE_AFTER_S` ago (if every one was, the least recently handed out)."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
    size = (_LAST - _FIRST + 1) // max(workers, 1)
    if not 1 <= span <= size:
        raise ValueError(f"span {span} does not fit a slice of {size} domain ids")
    base = _FIRST + worker * size
    slots = size - span + 1
    now = time.monotonic()
    start = os.getpid() * 7 + next(_domains) * span

    def last_handed(first: int) -> float:
        return max(_handed.get(first + i, -float("inf")) for i in range(span))

    candidates = [base + (start + k) % slots for k in range(slots)]
    free = [c for c in candidates if now - last_handed(c) >= REUSE_AFTER_S]
    first = free[0] if free else min(candidates, key=last_handed)
    for i in range(span):
        _handed[first + i] = now
    return first


class RosHarness:
    def __init__(self) -> None:
        if fastdds.host_profile_in_force():  # its nodes would not match each other
            raise RuntimeError(
                "a test ran the host in this process before: Fast DDS keeps the host's profile, "
                "under which two nodes of one context never match (tests/conftest.py: host_in_process)"
            )
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.context = Context()
        self.domain_id = fresh_domain_id()  # node processes a test starts join this domain
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = Spinner(context=self.context)
        self.nodes: list[rclpy.node.Node] = []

    def add(
        self,
        factory: Callable[..., rclpy.node.Node],
        params: dict[str, object] | None = None,
        **kwargs: object,
    ) -> rclpy.node.Node:
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        node = factory(context=self.context, parameter_overrides=overrides, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        gc.freeze()
        return node

    def spin_until(self, condition: Callable[[], bool], timeout: float, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(0.05)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(0.01)

    def close(self) -> None:
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.shutdown(context=self.context)
        gc.unfreeze()


def controller_node(controller: str) -> Callable[..., rclpy.node.Node]:
    """The controller node hosting the plugin ``controller``, under its default node name
    (what ``ros2 run flexlink_control <controller>`` starts), as a factory for :meth:`RosHarness.add`."""
    from flexlink_control.node.controller_node import PluginControllerNode

    return partial(PluginControllerNode, controller=controller)
