"""Commands an attacker who holds the claim can send, against a simulator spun in-process
over real DDS, in both timing modes (issue 32): one stamped 2³¹ − 1 s, and one naming a
joint the arm does not have. Neither is applied, each is counted for its publisher with
the reason, and the valid answers after it are applied (before: one command stamped
2³¹ − 1 s made every later valid one stale, 801 of them, said only as "watchdog: no
command"; the three-joint command was applied)."""

from __future__ import annotations

import numpy as np
import pytest
from probe import Probe
from ros_harness import DISCOVERY_TIMEOUT
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from flexlink_msgs_py import qos, topics
from flexlink_msgs_py.codec import convert
from flexlink_sim.node.simulator_node import SimulatorNode

FAR = (2**31 - 1) * 10**9  # the newest stamp a builtin_interfaces/Time holds [ns]


def _command(stamp_ns: int, effort: list[float], names: list[str] | None = None) -> JointState:
    names = names or [f"joint{i + 1}" for i in range(len(effort))]
    return JointState(name=names, effort=effort, header=Header(stamp=convert.ns_to_time(stamp_ns)))


class Answerer(Probe):
    """The probe, answering every ``joint_states`` with ``effort`` on ``joint_command``
    stamped with it, as the claim holder; ``attack`` (once, before its next answer)."""

    def __init__(self, lockstep: bool, **kwargs: object) -> None:
        super().__init__(lockstep, **kwargs)
        profile = qos.LOCKSTEP_QOS if lockstep else qos.COMMAND_WRITER_QOS
        self.command = self.create_publisher(JointState, topics.JOINT_COMMAND, profile)
        self.effort = [0.1, 0.2]
        self.attack: JointState | None = None
        state = qos.state_qos(lockstep)
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_states, state)

    def on_joint_states(self, msg: JointState) -> None:
        if self.attack is not None:
            self.command.publish(self.attack)
            self.attack = None
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.command.publish(_command(stamp, self.effort))


def _suite(ros, mode: str) -> tuple[Answerer, SimulatorNode]:
    lockstep = mode == "lockstep"
    answerer = ros.add(Answerer, lockstep=lockstep)
    params = {"preset": "book", "mode": mode, "command_source": "", "duration": 0.0}
    sim = ros.add(SimulatorNode, params if lockstep else {**params, "rate_hz": 200.0, "command_timeout": 0.5})
    ros.spin_until(lambda: sim.counts["steps"] > 20, DISCOVERY_TIMEOUT, "the answered steps")
    assert sim.gate.claim.holder == "/probe"
    return answerer, sim


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_command_stamped_far_ahead_is_dropped_and_locks_nothing(ros, mode):
    answerer, sim = _suite(ros, mode)
    answerer.attack = _command(FAR, [9.0, 9.0])
    reason = "stale" if mode == "lockstep" else "future"  # lockstep: not the step out's stamp
    claim = sim.gate.claim
    ros.spin_until(lambda: f"/probe {reason} 1" in claim.dropped_text(), DISCOVERY_TIMEOUT, "the drop")
    answerer.effort = [0.3, 0.4]
    steps = sim.counts["steps"]
    ros.spin_until(lambda: sim.counts["steps"] > steps + 20, DISCOVERY_TIMEOUT, "the valid answers after it")
    assert sim.sim.applied_effort.tolist() == [0.3, 0.4]
    assert 9.0 not in [e for m in answerer.got[topics.JOINT_STATES] for e in m.effort]  # never applied
    assert sim.status_values()["dropped_by_node"] == f"/probe {reason} 1"
    if mode == "realtime":
        said = "s after the newest state: it answers no state published (1 so far)"
        ros.spin_until(lambda: any(said in s.message for s in answerer.statuses()), DISCOVERY_TIMEOUT, "WARN")


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_command_naming_a_joint_the_arm_lacks_is_rejected_whole(ros, mode):
    answerer, sim = _suite(ros, mode)
    stamp = sim.realtime.newest_stamp if mode == "realtime" else sim.lockstep_stepping._stamp
    answerer.attack = _command(stamp or 0, [9.0, 9.0, 9.0])
    ros.spin_until(lambda: sim.counters["rejected_commands"] == 1, DISCOVERY_TIMEOUT, "the rejection")
    steps = sim.counts["steps"]
    ros.spin_until(lambda: sim.counts["steps"] > steps + 20, DISCOVERY_TIMEOUT, "the valid answers after it")
    assert 9.0 not in [e for m in answerer.got[topics.JOINT_STATES] for e in m.effort]
    assert np.array_equal(sim.sim.applied_effort, [0.1, 0.2])
    # lockstep: the rejected answer answers its step, holding the last valid command, so
    # the valid answer to the same step that follows it is an answer to an old step
    dropped = "/probe rejected 1" + (" stale 1" if mode == "lockstep" else "")
    assert sim.status_values()["dropped_by_node"] == dropped
    ros.spin_until(
        lambda: any(s.message.startswith("rejected command on joint_command") for s in answerer.statuses()),
        DISCOVERY_TIMEOUT,
        "the WARN",
    )
