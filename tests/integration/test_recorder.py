"""The recorder node writes a rosbag2 that rosbags reads back, in either storage."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_harness import DISCOVERY_TIMEOUT, controller_node, fresh_domain_id
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py import topics
from flexlink_msgs_py.bag.recorder_node import RecorderNode
from flexlink_msgs_py.parameters.on_node import ParameterError
from flexlink_sim.node.simulator_node import SimulatorNode

InverseDynamicsNode = controller_node("inverse_dynamics")

SIM_TOPICS = [
    topics.JOINT_STATES,
    topics.STRAIN,
    topics.TRUE_STATE,
    topics.END_EFFECTOR,
    topics.CONTACT_WRENCH,
    topics.ARM_MARKER,
]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_recorded_bag_reads_back(ros, tmp_path, storage):
    bag = tmp_path / "bag"
    rec = ros.add(
        RecorderNode, {"bag": str(bag), "storage": storage, "mode": "lockstep", "use_sim_time": True}
    )
    ros.add(
        InverseDynamicsNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "state_source": "truth",
            "setpoint": [1.0, 1.4],
            "kp": [0.2, 0.2],
            "lockstep_command_subscribers": 2,
            "kd": [0.1, 0.1],
        },
    )
    sim = ros.add(
        SimulatorNode,
        {
            "preset": "book",
            "mode": "lockstep",
            "duration": 0.2,
            "start_subscribers": [f"{t}=1" for t in SIM_TOPICS] + ["/clock=2"],
        },
    )
    ros.spin_until(lambda: sim.done, 30.0, "the run")
    ros.spin_until(
        lambda: rec.counts.get(topics.JOINT_STATES, 0) == 201, DISCOVERY_TIMEOUT, "the last message"
    )
    ros.spin_until(lambda: rec.counts.get(topics.JOINT_COMMAND, 0) >= 200, DISCOVERY_TIMEOUT, "the commands")
    rec.close()
    typestore = get_typestore(Stores.ROS2_KILTED)
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for t in (
            "/joint_states",
            "/strain",
            "/sim/true_state",
            "/end_effector",
            "/contact_wrench",
            "/clock",
        ):
            assert counts[t] == 201, (t, counts)
        assert counts["/joint_command"] >= 200
        conn = next(c for c in reader.connections if c.topic == "/sim/true_state")
        assert conn.msgtype == "sensor_msgs/msg/JointState"
        last = None
        for _, _, data in reader.messages(connections=[conn]):
            last = typestore.deserialize_cdr(data, conn.msgtype)
        assert last is not None
        np.testing.assert_allclose(last.position, sim.sim.x[:6], rtol=0, atol=0)
    suffix = ".mcap" if storage == "mcap" else ".db3"
    assert any(p.suffix == suffix for p in bag.iterdir())


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_step_0_waits_for_the_recorder_whose_readers_have_matched_and_the_bag_starts_there(
    ros, tmp_path, mode
):
    """The recorder says 'ready' on recorder/status only once its readers have matched the
    publishers it expects; a simulator with wait_for_recorder does not step before that, so
    the bag's first /clock is step 0 (in real time /clock goes out only when subscribed)."""
    lockstep = mode == "lockstep"
    sim = ros.add(
        SimulatorNode,
        {"preset": "book", "mode": mode, "rate_hz": 200.0, "duration": 0.2, "wait_for_recorder": True},
    )
    ros.spin_for(0.3)  # 60 periods: a simulator that did not wait would have stepped
    assert not sim.started
    assert sim.counts["steps"] == 0
    expected = [f"{t}=1" for t in (*SIM_TOPICS, topics.CLOCK, topics.JOINT_COMMAND)]
    rec = ros.add(
        RecorderNode,
        {"bag": str(tmp_path / "bag"), "mode": mode, "use_sim_time": lockstep, "ready_publishers": expected},
    )
    ros.spin_for(0.3)  # no controller: its joint_command reader has nothing to match
    assert not rec.ready
    assert rec.unmatched() == {topics.JOINT_COMMAND: (0, 1)}
    assert not sim.started
    ros.add(
        InverseDynamicsNode,
        {
            "preset": "book",
            "mode": mode,
            "state_source": "truth",
            "setpoint": [1.0, 1.4],
            "lockstep_command_subscribers": 2,
            "use_sim_time": lockstep,
        },
    )
    ros.spin_until(lambda: rec.ready, DISCOVERY_TIMEOUT, "the recorder's readers")
    ros.spin_until(lambda: sim.done, 30.0, "the run")
    ros.spin_until(lambda: rec.counts.get(topics.CLOCK, 0) >= 41, DISCOVERY_TIMEOUT, "the last step")
    rec.close()
    with Reader(tmp_path / "bag") as reader:
        conn = next(c for c in reader.connections if c.topic == "/clock")
        first = next(iter(reader.messages(connections=[conn])))
        clock = get_typestore(Stores.ROS2_KILTED).deserialize_cdr(first[2], conn.msgtype).clock
        assert (clock.sec, clock.nanosec) == (0, 0)
        assert not any(c.topic == "/recorder/status" for c in reader.connections)


def test_ready_publishers_name_recorded_topics(ros, tmp_path):
    with pytest.raises(ParameterError, match="'ready_publishers'"):
        ros.add(RecorderNode, {"bag": str(tmp_path / "a"), "ready_publishers": ["joint_states"]})
    with pytest.raises(ParameterError, match="'ready_publishers'"):
        ros.add(
            RecorderNode,
            {"bag": str(tmp_path / "b"), "topics": ["strain"], "ready_publishers": ["joint_states=1"]},
        )


def test_recorder_refuses_an_existing_directory(ros, tmp_path):
    with pytest.raises(ParameterError, match="exists"):
        ros.add(RecorderNode, {"bag": str(tmp_path)})
    with pytest.raises(ParameterError, match=r"'topics\[0\]' must be one of"):
        ros.add(RecorderNode, {"bag": str(tmp_path / "new"), "topics": ["not_a_topic"]})


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_recorder_process_closes_the_bag_on_signal(tmp_path, sig):
    bag = tmp_path / "bag"
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(fresh_domain_id()),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexlink_msgs_py.bag.recorder_node", "--ros-args", "-p", f"bag:={bag}"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    deadline = time.monotonic() + 30
    while not bag.exists():
        assert time.monotonic() < deadline, "the recorder did not start in 30 s"
        assert proc.poll() is None, "the recorder exited early"
        time.sleep(0.05)
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert (bag / "metadata.yaml").is_file()  # written by a clean close only
    with Reader(bag) as reader:
        assert reader.message_count == 0


def test_a_killed_recorder_leaves_what_it_wrote_recoverable(tmp_path):
    """SIGKILL leaves an MCAP file without footer or metadata.yaml, which rosbags cannot
    open; scripts/recover_bag.py rewrites every message of the chunks on disk into a
    complete bag: a gap-free prefix of what was sent, in order."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.node import Node
    from ros_harness import RosHarness
    from script_module import run_script
    from sensor_msgs.msg import JointState

    from flexlink_msgs_py import qos
    from flexlink_msgs_py.codec import convert

    ros = RosHarness()
    bag = tmp_path / "bag"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros.domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    cmd = [sys.executable, "-m", "flexlink_msgs_py.bag.recorder_node", "--ros-args"]
    cmd += ["-p", f"bag:={bag}", "-p", "mode:=lockstep", "-p", f"topics:=['{topics.JOINT_STATES}']"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        feeder = ros.add(lambda **kw: Node("feeder", **kw))
        pub = feeder.create_publisher(JointState, topics.JOINT_STATES, qos.LOCKSTEP_QOS)
        ros.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0, "the recorder")
        sent = 30_000
        for k in range(sent):
            message = convert.joint_state(k * 1_000_000, ["joint1", "joint2"], np.full(2, k), np.zeros(2))
            for _ in range(100):  # a full history (keep-all, 1000) blocks 100 ms, then refuses:
                try:  # the recorder is behind (a loaded machine); it is given time, as a writer's pace
                    pub.publish(message)
                    break
                except _rclpy.RCLError:
                    ros.spin_for(0.05)
            else:
                raise AssertionError(f"the recorder took no message for 15 s at {k}")
        mcap = bag / "bag.mcap"
        ros.spin_until(lambda: mcap.exists() and mcap.stat().st_size > 1_500_000, 30.0, "chunks on disk")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ros.close()
    assert not (bag / "metadata.yaml").exists()
    out = run_script("recover_bag", str(bag), str(tmp_path / "recovered"))
    assert out.returncode == 0, out.stdout + out.stderr
    typestore = get_typestore(Stores.ROS2_KILTED)
    with Reader(tmp_path / "recovered") as reader:
        stamps = [
            convert.time_to_ns(typestore.deserialize_cdr(raw, conn.msgtype).header.stamp)
            for conn, _, raw in reader.messages()
        ]
    assert 1000 <= len(stamps) <= sent
    assert stamps == [k * 1_000_000 for k in range(len(stamps))]
    again = run_script("recover_bag", str(bag), str(tmp_path / "recovered"))
    assert again.returncode == 2  # never overwrites
    assert "exists already" in again.stderr


def test_in_lockstep_a_stamped_message_is_logged_at_its_stamp(ros, tmp_path):
    """A sample repaired late by the reliable protocol arrives after later ones; logged
    at its stamp (the step's sim time) it keeps its place. The stamps here are sent out
    of order, and far from the recorder's own clock; the covariance has no stamp."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from flexlink_msgs_py import qos
    from flexlink_msgs_py.codec import convert

    bag = tmp_path / "bag"
    rec = ros.add(
        RecorderNode,
        {"bag": str(bag), "mode": "lockstep", "topics": [topics.JOINT_COMMAND, topics.STATE_COVARIANCE]},
    )
    sender = Node("sender", context=ros.context)
    ros.nodes.append(sender)
    ros.executor.add_node(sender)
    pub = sender.create_publisher(JointState, topics.JOINT_COMMAND, qos.LOCKSTEP_QOS)
    cov = sender.create_publisher(Float64MultiArray, topics.STATE_COVARIANCE, qos.LOCKSTEP_QOS)
    ros.spin_until(
        lambda: bool(pub.get_subscription_count() and cov.get_subscription_count()),
        DISCOVERY_TIMEOUT,
        "the recorder",
    )
    for stamp_s in (7.0, 5.0, 6.0):
        msg = JointState(name=["joint1"], effort=[stamp_s])
        msg.header.stamp = convert.ns_to_time(round(stamp_s * 1e9))
        pub.publish(msg)
    cov.publish(Float64MultiArray(data=[1.0]))
    ros.spin_until(lambda: sum(rec.counts.values()) == 4, DISCOVERY_TIMEOUT, "four messages")
    rec.close()
    with Reader(bag) as reader:
        logged = {c.topic: [t for _, t, _ in reader.messages(connections=[c])] for c in reader.connections}
    assert logged["/joint_command"] == [5_000_000_000, 6_000_000_000, 7_000_000_000]
    assert len(logged["/state_covariance"]) == 1  # at its arrival: it has no stamp


def test_the_bag_names_the_node_behind_each_command(ros, tmp_path):
    """Each command's publisher (its GID, named by the graph) is kept as spans in the
    bag's metadata: here a controller, a second node commanding at the same time, and
    the controller again."""
    import yaml
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from flexlink_msgs_py import qos
    from flexlink_msgs_py.bag.sources import SOURCES_KEY, load_spans

    bag = tmp_path / "bag"
    rec = ros.add(RecorderNode, {"bag": str(bag), "topics": [topics.EFFORT_COMMANDS]})
    pubs = {}
    for name in ("my_controller", "intruder"):
        node = Node(name, context=ros.context)
        ros.nodes.append(node)
        ros.executor.add_node(node)
        pubs[name] = node.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, qos.COMMAND_QOS)
    ros.spin_until(
        lambda: all(p.get_subscription_count() for p in pubs.values()), DISCOVERY_TIMEOUT, "the recorder"
    )
    sent = 0
    for who, count in (("my_controller", 3), ("intruder", 2), ("my_controller", 1)):
        for _ in range(count):
            pubs[who].publish(Float64MultiArray(data=[0.1, 0.2]))
        sent += count
        ros.spin_until(lambda s=sent: sum(rec.counts.values()) == s, DISCOVERY_TIMEOUT, f"{sent} commands")
    rec.close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    spans = load_spans(meta["custom_data"][SOURCES_KEY])
    assert [(s.topic, s.publisher, s.count) for s in spans] == [
        (topics.EFFORT_COMMANDS, "/my_controller", 4),
        (topics.EFFORT_COMMANDS, "/intruder", 2),
    ]
    assert spans[1].first_ns <= spans[0].last_ns  # the intruder commanded while the controller did
