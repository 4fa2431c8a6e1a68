"""The simulator's command gate on a real node: every command a publisher sends is
counted once by the verdict it finally gets, however alike its commands are."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from rclpy.node import Node
from rclpy.serialization import serialize_message
from ros_harness import RosHarness
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from flexlink_msgs_py import topics
from flexlink_msgs_py.codec.handoff_status import ControllerStatus
from flexlink_sim.node.command_inputs import CommandGate


class _Host(Node):
    """What the gate needs of the simulator: a node with its timing mode."""

    def __init__(self, *, lockstep: bool, **kwargs: object) -> None:
        super().__init__("gate_host", **kwargs)  # type: ignore[arg-type]
        self.lockstep = lockstep


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    harness = RosHarness()
    yield harness
    harness.close()


def _stamped(t: float) -> bytes:
    msg = JointState(name=["joint1", "joint2"], effort=[3.0, -3.0])
    msg.header.stamp.nanosec = round(t * 1e9)
    return bytes(serialize_message(msg))


def _effort(values: list[float]) -> bytes:
    return bytes(serialize_message(Float64MultiArray(data=values)))


@pytest.mark.parametrize("alike", [True, False], ids=["identical", "distinct"])
def test_held_commands_of_an_unnamed_publisher_are_all_refused_at_the_end(ros, alike):
    applied: list[bytes] = []
    warnings: list[str] = []
    host = ros.add(_Host, lockstep=True)
    gate = CommandGate(
        host, [topics.EFFORT_COMMANDS], "handoff", lambda _t, d, _w: applied.append(d), warnings.append
    )
    ghost = bytes(range(16))  # a GID no publisher of the graph has: never named
    sent = 7
    for k in range(sent):
        data = _effort([0.5, -0.25] if alike else [0.5, float(k)])
        gate.on_raw_command(topics.EFFORT_COMMANDS, data, {"publisher_gid": {"data": ghost}})
    assert applied == []  # nobody holds the claim: nothing reaches the arm
    gate.finish()
    name = f"an unnamed publisher (GID {ghost.hex()})"
    assert gate.claim.refused == {name: sent}
    assert gate.claim.superseded == 0
    assert len(warnings) == 1
    assert name in warnings[0]


def test_a_command_without_a_gid_is_applied_and_counted(ros):
    applied: list[bytes] = []
    host = ros.add(_Host, lockstep=False)
    gate = CommandGate(host, [topics.EFFORT_COMMANDS], "", lambda _t, d, _w: applied.append(d), print)
    data = _effort([1.0, 2.0])
    gate.on_raw_command(topics.EFFORT_COMMANDS, data, {})
    assert applied == [data]
    assert gate.unidentified == 1


class _NamedAfter:
    """A publisher directory whose graph names the publisher only from its ``after``-th
    lookup on (discovery catching up between two commands)."""

    def __init__(self, name: str, after: int) -> None:
        self.name, self.after, self.calls = name, after, 0

    def lookup(self, _topic: str, _gid: str, force: bool = False) -> str | None:
        self.calls += 1
        return self.name if self.calls >= self.after else None


@pytest.mark.parametrize("topic", [topics.EFFORT_COMMANDS, topics.JOINT_COMMAND])
def test_a_held_command_is_counted_when_its_publisher_is_named_before_the_timer_judges_it(ros, topic):
    """The first command waits (its publisher not named yet); the second comes once the
    graph names it, before the 10 ms hold timer judged the first again: both are refused
    (before, the held one was dropped uncounted: 800 of 802 in two CI runs)."""
    warnings: list[str] = []
    host = ros.add(_Host, lockstep=True)
    gate = CommandGate(host, [topic], "handoff", lambda _t, _d, _w: pytest.fail("applied"), warnings.append)
    gate.claim.on_status(ControllerStatus("/energy_controller", True, -1))
    gate.directory = _NamedAfter("/intruder", after=2)
    gid = bytes(range(16))
    data = _effort([3.0, -3.0]) if topic == topics.EFFORT_COMMANDS else _stamped(0.001)
    for _ in range(2):
        gate.on_raw_command(topic, data, {"publisher_gid": {"data": gid}})
    assert gate.claim.refused == {"/intruder": 2}
    gate.finish()  # nothing is held any more: nothing more is counted
    assert gate.claim.refused == {"/intruder": 2}
