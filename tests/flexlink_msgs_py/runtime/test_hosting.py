"""The host's deliveries between its nodes (flexlink_msgs_py.runtime.hosting), on real
rclpy publishers: order, barriers, latched statuses, lifecycle, and DDS for the others."""

from __future__ import annotations

import pytest
from rclpy.lifecycle import LifecycleNode
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_harness import DISCOVERY_TIMEOUT, RosHarness
from std_msgs.msg import String

from flexlink_msgs_py.runtime.hosting import Hosting

pytestmark = pytest.mark.ros

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


def _node(ros: RosHarness, name: str):
    from rclpy.node import Node

    return ros.add(lambda **kw: Node(name, **kw))


def _listen(ros: RosHarness, pub, topic: str, depth: int) -> list[str]:
    """What a listener node outside the hosting hears on ``topic``, once it matched ``pub``."""
    heard: list[str] = []
    listener = _node(ros, f"{topic}_listener")
    listener.create_subscription(String, topic, lambda msg: heard.append(msg.data), depth)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, DISCOVERY_TIMEOUT, "the listener")
    return heard


def test_messages_reach_the_handlers_in_order_and_stop_at_a_barrier(ros):
    node = _node(ros, "hosting_order")
    a, b = node.create_publisher(String, "a", 10), node.create_publisher(String, "b", 10)
    hosting = Hosting()
    got: list[tuple[str, str, str]] = []
    hosting.subscribe("/a", "/x", lambda msg, sender: got.append(("a", msg.data, sender)))

    def on_b(msg: String, sender: str) -> None:  # answers on a, as a controller answers a state
        got.append(("b", msg.data, sender))
        hosting.publish(a, String(data=f"answer to {msg.data}"), "/y")

    hosting.subscribe("/b", "/y", on_b)
    publish = hosting.publisher("/sim")
    publish(a, String(data="1"))
    publish(b, String(data="2"))
    publish(a, String(data="3"))
    assert got == []  # nothing before the drain
    assert hosting.drain(barriers={"/b"})  # stopped after /b, "3" and the answer still queued
    assert got == [("a", "1", "/sim"), ("b", "2", "/sim")]
    assert not hosting.drain()
    assert got[2:] == [("a", "3", "/sim"), ("a", "answer to 2", "/y")]
    assert not hosting.pending
    assert set(hosting.take_stages()) == {"/x", "/y", "publish"}


def test_a_late_subscriber_gets_each_latched_publishers_last_message_once(ros):
    node = _node(ros, "hosting_latched")
    status = node.create_publisher(String, "status", LATCHED)
    hosting = Hosting()
    early: list[str] = []
    hosting.subscribe("/status", "/early", lambda msg, _s: early.append(msg.data))
    hosting.publish(status, String(data="active"), "/c1")
    hosting.publish(status, String(data="inactive"), "/c2")
    late: list[str] = []
    hosting.subscribe("/status", "/late", lambda msg, _s: late.append(msg.data))  # before the drain
    hosting.drain()
    assert early == ["active", "inactive"]
    assert late == ["active", "inactive"]  # delivered as queued, not replayed as well
    later: list[str] = []
    hosting.subscribe("/status", "/later", lambda msg, _s: later.append(msg.data))
    hosting.drain()
    assert later == ["active", "inactive"]  # the last of each publisher
    assert early == ["active", "inactive"]  # nobody else twice


def test_an_inactive_lifecycle_publisher_delivers_nothing(ros):
    node = ros.add(lambda **kw: LifecycleNode("hosting_lifecycle", **kw))
    command = node.create_lifecycle_publisher(String, "command", 10)  # inactive until activated
    hosting = Hosting()
    got: list[str] = []
    unsubscribe = hosting.subscribe("/command", "/sim", lambda msg, _s: got.append(msg.data))
    hosting.publish(command, String(data="while inactive"), "/c")
    hosting.drain()
    assert got == []
    command.on_activate(None)
    hosting.publish(command, String(data="active"), "/c")
    hosting.drain()
    assert got == ["active"]
    unsubscribe()
    hosting.publish(command, String(data="after unsubscribing"), "/c")
    hosting.drain()
    assert got == ["active"]


@pytest.mark.parametrize("thread", [False, True], ids=["in_the_loop", "publishing_thread"])
def test_what_is_delivered_is_published_on_dds_in_order(ros, thread):
    node = _node(ros, "hosting_dds")
    pub = node.create_publisher(String, "out", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    heard = _listen(ros, pub, "out", 100)
    hosting = Hosting()
    if thread:
        hosting.start_thread()
    for k in range(50):
        hosting.publish(pub, String(data=str(k)), "/sim")
        hosting.drain()
    hosting.published()
    hosting.stop_thread()
    ros.spin_until(lambda: len(heard) == 50, DISCOVERY_TIMEOUT, "50 messages")
    assert heard == [str(k) for k in range(50)]
    assert hosting.publish_failures == 0


@pytest.mark.parametrize("thread", [False, True], ids=["in_the_loop", "publishing_thread"])
def test_a_message_queued_while_active_goes_out_though_its_publisher_was_deactivated_since(ros, thread):
    """The old controller's last answer of a switch: queued while its lifecycle publisher
    was active, and deactivated by the switch before it went out on DDS (from the
    publishing thread, after the service call between two ticks). The simulator applied
    it, so the recorder must get it too: rclpy's own publish of a deactivated lifecycle
    publisher dropped it (a CI run's bag lacked it)."""
    node = ros.add(lambda **kw: LifecycleNode("hosting_switch", **kw))
    command = node.create_lifecycle_publisher(
        String, "switch_command", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    )
    heard = _listen(ros, command, "switch_command", 10)
    hosting = Hosting()
    if thread:
        hosting.start_thread()
    got: list[str] = []
    hosting.subscribe("/switch_command", "/sim", lambda msg, _s: got.append(msg.data))
    command.on_activate(None)
    hosting.publish(command, String(data="last answer"), "/c")
    command.on_deactivate(None)  # the switch, before the message went out
    hosting.publish(command, String(data="while inactive"), "/c")  # dropped, as ever
    hosting.drain()
    hosting.stop_thread()
    ros.spin_until(lambda: heard == ["last answer"], DISCOVERY_TIMEOUT, "the last answer on DDS")
    assert got == ["last answer"]


def test_nothing_is_sent_on_dds_for_nobody_but_a_latched_status_always_is(ros):
    """A lockstep study records in the host: its ~11 messages a step reach no one over DDS
    and are not sent (~4 µs each); a transient-local status is, for whoever joins later."""
    node = _node(ros, "hosting_unsent")
    volatile = node.create_publisher(String, "nobody", 10)
    latched = node.create_publisher(String, "nobody_latched", LATCHED)
    hosting = Hosting()
    got: list[str] = []
    hosting.subscribe("/nobody", "/recorder", lambda msg, _s: got.append(msg.data))
    for k in range(3):
        hosting.publish(volatile, String(data=str(k)), "/sim")
    hosting.publish(latched, String(data="status"), "/c")
    hosting.drain()
    assert got == ["0", "1", "2"]  # the hosted subscriber has them all
    assert hosting.unsent == 3  # the volatile ones: nobody over DDS
    heard: list[str] = []
    listener = _node(ros, "hosting_unsent_listener")
    listener.create_subscription(String, "nobody_latched", lambda msg: heard.append(msg.data), LATCHED)
    ros.spin_until(lambda: heard == ["status"], DISCOVERY_TIMEOUT, "the latched status, sent")
