"""The node side of the pins: a message held while its publisher was unnamed keeps its
place before the publisher's later ones (a real node; the graph's names are scripted)."""

from __future__ import annotations

import pytest
from rclpy.node import Node
from ros_harness import RosHarness

from flexlink_msgs_py.runtime.pinning import PinnedInputs

pytestmark = pytest.mark.ros


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


SIM, OTHER = b"\x01" * 16, b"\x02" * 16


def pinned_node(ros, names: dict[str, str]) -> tuple[PinnedInputs, list[str], list[str]]:
    node = ros.add(lambda **kw: Node("pinning_test", **kw))
    said: list[str] = []
    pinned = PinnedInputs(node, {"joint_states": {"/simulator"}}, said.append)
    pinned.directory.lookup = lambda topic, key, force=False: names.get(key)  # the graph, scripted
    got: list[str] = []
    return pinned, got, said


def info(gid: bytes) -> dict:
    return {"publisher_gid": {"data": gid}}


def test_a_held_message_goes_before_its_publishers_next_one_and_only_once(ros):
    names: dict[str, str] = {}
    pinned, got, _ = pinned_node(ros, names)
    callback = pinned.callback("joint_states", got.append)
    callback("step 0", info(SIM))  # its node's name has not come: held
    assert got == []
    names[SIM.hex()] = "/simulator"
    callback("step 0 again", info(SIM))  # a lockstep re-send, now from a named publisher
    assert got == ["step 0", "step 0 again"]
    pinned.on_hold_timer()
    callback("step 1", info(SIM))
    assert got == ["step 0", "step 0 again", "step 1"]  # nothing twice, nothing out of order


def test_the_hold_timer_delivers_once_the_name_comes_and_refuses_others(ros):
    names: dict[str, str] = {}
    pinned, got, said = pinned_node(ros, names)
    callback = pinned.callback("joint_states", got.append)
    callback("step 0", info(SIM))
    callback("fake", info(OTHER))
    names.update({SIM.hex(): "/simulator", OTHER.hex(): "/spoofer"})
    pinned.on_hold_timer()
    assert got == ["step 0"]
    assert pinned.status()["refused_inputs_by_node"] == "/spoofer 1"
    assert said == [
        "refused joint_states from /spoofer: 1 so far; taken only from /simulator (input_sources)"
    ]
