"""An overloaded real-time loop says so, with real nodes spinning: the
simulator's WARN with its figures while a callback of the same executor stalls it, and
its OK when that stops; a controller whose law is slower than the period, the same."""

from __future__ import annotations

import time
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from flexlink_control.laws.baselines import JointPD
from flexlink_control.node.controller_node import ControllerNode
from flexlink_msgs_py import qos, topics
from flexlink_sim.node.simulator_node import SimulatorNode

pytestmark = pytest.mark.realtime  # tier (tests/conftest.py): wall-clock behaviour


class Listener(Node):
    """Every /diagnostics status: (node, level, message), with the time it came."""

    def __init__(self, **kwargs: Any):
        super().__init__("listener", **kwargs)
        self.got: list[tuple[float, str, int, str]] = []
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics, qos.STATUS_QOS)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(bytes(s.level), "little")
            self.got.append((time.monotonic(), s.name, level, s.message))

    def of(self, node: str) -> list[tuple[float, str, int, str]]:
        return [g for g in self.got if g[1] == node]


class Staller(Node):
    """Takes 8 ms of every 10 ms from the executor while ``stalling``."""

    def __init__(self, **kwargs: Any):
        super().__init__("staller", **kwargs)
        self.stalling = True
        self.create_timer(0.01, self.on_timer)

    def on_timer(self) -> None:
        if self.stalling:
            time.sleep(0.008)


def wait_for(ros, listener: Listener, node: str, level: int, starts: str, timeout: float = 10.0):
    ros.spin_until(
        lambda: any(g[2] == level and g[3].startswith(starts) for g in listener.of(node)),
        timeout,
        f"{node}: {starts!r}",
    )
    return next(g for g in listener.of(node) if g[2] == level and g[3].startswith(starts))


def test_a_stalled_simulator_warns_with_its_figures_and_says_ok_when_it_recovers(ros):
    listener = ros.add(Listener)
    staller = ros.add(Staller)
    # thresholds that tell the staged stall (~0.4x real time, ~65 % of periods missed) from
    # this machine's noise: with the defaults (0.98x, 1 %) a CI run judged a second after
    # the stall overloaded at 0.98x and 9 of 501 periods missed, and the status after the
    # OK was a WARN again
    thresholds = {"overload_min_real_time_factor": 0.9, "overload_max_missed_fraction": 0.05}
    ros.add(SimulatorNode, {"preset": "deluca", "rate_hz": 500.0, **thresholds})
    warn = wait_for(ros, listener, "/simulator", 1, "not keeping real time: ")
    # e.g. "not keeping real time: 0.35× real time, 320 of 500 periods missed (64 %) over 1.0 s"
    assert " real time, " in warn[3]
    assert " periods missed (" in warn[3]
    staller.stalling = False
    ok = wait_for(ros, listener, "/simulator", 0, "real time again: ")
    assert ok[0] > warn[0]
    # whether it then stays quiet is this machine's load (another test beside it): the
    # judge's one OK after a WARN and its quiet after that are tested on an injected clock
    # (tests/flexlink_msgs_py/runtime/test_overload.py)


class SlowPD(ControllerNode):
    """The joint PD baseline, 3 ms a command while ``slow`` (the period is 2 ms)."""

    controller = "joint_pd"

    def __init__(self, **kwargs: Any):
        super().__init__("slow_pd", **kwargs)
        self.slow = False
        self.start()

    def make_law(self, gains: Any) -> Any:
        law, node = JointPD(gains), self

        class Slow:
            inputs = law.inputs

            def reset(self) -> None:
                law.reset()

            def compute(self, sample: Any, reference: Any) -> Any:
                if node.slow:
                    time.sleep(0.003)
                return law.compute(sample, reference)

        return Slow()


def test_a_controller_slower_than_the_period_warns_and_says_ok_when_it_keeps_up(ros):
    listener = ros.add(Listener)
    ctrl = ros.add(SlowPD, {"preset": "deluca", "controller": "joint_pd", "setpoint": [0.2, 0.3]})
    ros.add(SimulatorNode, {"preset": "deluca", "rate_hz": 500.0})
    # 2 s at 500 Hz to learn the period (the median gap): the slow answers come later
    ros.spin_until(lambda: ctrl.counters["commands"] > 1000, 10.0, "the controller keeping up")
    ctrl.slow = True  # from now on each answer takes longer than the period it has seen
    warn = wait_for(ros, listener, "/slow_pd", 1, "not keeping up: ")
    assert " computations longer than their period (" in warn[3]
    assert ", the longest " in warn[3]
    ctrl.slow = False
    ok = wait_for(ros, listener, "/slow_pd", 0, "keeping up again: ")
    assert ok[0] > warn[0]


def test_in_separate_processes_a_slow_controller_warns_then_says_ok(ros):
    """The simulator and a controller each in its own process (real time, 500 Hz); the
    controller's law takes 3 ms from 2 s to 4.5 s after its start."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(ros.domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }
    listener = ros.add(Listener)
    base = ["--ros-args", "-p", "preset:=deluca"]
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                str(Path(__file__).parent / "slow_controller.py"),
                *base,
                "-p",
                "controller:=joint_pd",
            ],
            env=env,
        ),
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "flexlink_sim.node.simulator_node",
                *base,
                "-p",
                "rate_hz:=500.0",
                "-p",
                "command_source:=handoff",
            ],
            env=env,
        ),
    ]
    try:
        warn = wait_for(ros, listener, "/slow_pd", 1, "not keeping up: ", timeout=30.0)
        ok = wait_for(ros, listener, "/slow_pd", 0, "keeping up again: ", timeout=15.0)
        assert ok[0] > warn[0]
        assert " computations longer than their period (" in warn[3]
        assert [g for g in listener.of("/simulator") if g[3].startswith("refused")] == []
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            finally:
                if p.poll() is None:
                    p.kill()
                    p.wait()
