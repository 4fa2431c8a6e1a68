"""The command topics on the wire: stamped joint_command and ros2_control's effort array."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from flexlink_msgs_py import topics
from flexlink_msgs_py.codec import cdr
from flexlink_msgs_py.codec.command_topics import COMMAND_TOPICS, CommandReader, CommandWriter
from flexlink_msgs_py.errors import ConversionError


@pytest.mark.parametrize("topic", COMMAND_TOPICS)
def test_a_written_command_reads_back_and_is_what_rclpy_reads(topic: str) -> None:
    tau, theta_d, theta_d_dot = np.array([0.25, -1.5, 3.0]), np.array([0.1, 0.2, 0.3]), np.array([0, -1, 2.0])
    data = CommandWriter(3, topic).encode(1_234_000_000, tau, theta_d, theta_d_dot)
    got, stamp = CommandReader(3).read(topic, data)
    np.testing.assert_array_equal(got, tau)
    if topic == topics.JOINT_COMMAND:
        assert stamp == 1_234_000_000
        msg = deserialize_message(data, JointState)
        assert list(msg.name) == ["joint1", "joint2", "joint3"]
        assert list(msg.effort) == list(tau)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_000_000)
        # the reference the law followed, for the record (the simulator applies the effort)
        assert (list(msg.position), list(msg.velocity)) == (list(theta_d), list(theta_d_dot))
    else:
        assert stamp is None  # ros2_control's command carries no stamp
        assert list(deserialize_message(data, Float64MultiArray).data) == list(tau)


def test_commands_from_other_senders_are_read_by_name_and_validated() -> None:
    reader = CommandReader(2)
    msg = JointState(name=["joint2", "joint1"], effort=[2.0, 1.0])
    msg.header.stamp.sec = 3
    tau, stamp = reader.read(topics.JOINT_COMMAND, serialize_message(msg))
    assert list(tau) == [1.0, 2.0]
    assert stamp == 3_000_000_000
    with_state = JointState(name=["joint1", "joint2"], position=[0.0, 0.0], effort=[1.0, 2.0])
    assert list(reader.read(topics.JOINT_COMMAND, serialize_message(with_state))[0]) == [1.0, 2.0]
    bad = [
        (topics.JOINT_COMMAND, JointState(name=["joint1", "joint2"]), "effort is required"),
        (topics.JOINT_COMMAND, JointState(name=["joint1"], effort=[1.0]), "missing names"),
        (
            topics.JOINT_COMMAND,
            JointState(name=["joint1", "joint2", "joint3"], effort=[1.0, 2.0, 3.0]),
            r"names \['joint3'\] are not joints of this arm \(\['joint1', 'joint2'\]\)",
        ),
        (topics.JOINT_COMMAND, JointState(name=["joint1", "joint2"], effort=[1.0, np.nan]), "non-finite"),
        (topics.EFFORT_COMMANDS, Float64MultiArray(data=[1.0]), "expected 2 efforts"),
        (topics.EFFORT_COMMANDS, Float64MultiArray(data=[1.0, np.inf]), "non-finite"),
    ]
    for topic, message, match in bad:
        with pytest.raises(ConversionError, match=match):
            reader.read(topic, serialize_message(message))
    with pytest.raises(ConversionError, match="truncated"):
        reader.read(topics.EFFORT_COMMANDS, cdr.encode_float64_array([1.0, 2.0])[:-4])


def test_a_writer_refuses_a_wrong_size_or_an_unknown_topic() -> None:
    for topic in COMMAND_TOPICS:
        with pytest.raises(ConversionError):
            CommandWriter(2, topic).encode(0, np.zeros(3), np.zeros(2), np.zeros(2))
    for short in ((np.zeros(1), np.zeros(2)), (np.zeros(2), np.zeros(3))):
        with pytest.raises(ConversionError):
            CommandWriter(2, topics.JOINT_COMMAND).encode(0, np.zeros(2), *short)
    with pytest.raises(ValueError, match="not a command topic"):
        CommandWriter(2, "joint_states")
