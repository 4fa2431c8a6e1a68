"""The simulator's command gate on a real node: every command a publisher sends is
counted once by the verdict it finally gets, however alike its commands are."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from rclpy.node import Node
from rclpy.serialization import serialize_message
from ros_harness import RosHarness
from std_msgs.msg import Float64MultiArray

from flexlink_msgs_py import topics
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


def _effort(values: list[float]) -> bytes:
    return bytes(serialize_message(Float64MultiArray(data=values)))


@pytest.mark.parametrize("alike", [True, False], ids=["identical", "distinct"])
def test_held_commands_of_an_unnamed_publisher_are_all_refused_at_the_end(ros, alike):
    applied: list[bytes] = []
    warnings: list[str] = []
    host = ros.add(_Host, lockstep=True)
    gate = CommandGate(
        host, [topics.EFFORT_COMMANDS], "handoff", lambda _t, d: applied.append(d), warnings.append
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
    gate = CommandGate(host, [topics.EFFORT_COMMANDS], "", lambda _t, d: applied.append(d), print)
    data = _effort([1.0, 2.0])
    gate.on_raw_command(topics.EFFORT_COMMANDS, data, {})
    assert applied == [data]
    assert gate.unidentified == 1
