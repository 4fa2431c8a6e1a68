"""flexlink_msgs_py.runtime.fastdds: the suite's Fast DDS profile, loaded by Fast DDS
itself, and the wait for reliable readers' acknowledgements."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import DISCOVERY_TIMEOUT, RosHarness, fresh_domain_id
from std_msgs.msg import String

from flexlink_control.suite import wiring
from flexlink_msgs_py.runtime import fastdds

NS = {"dds": "http://www.eprosima.com"}

#: a process that builds a node with a reliable publisher under the profile of its environment
PUBLISHER = textwrap.dedent(
    """
    import rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node("profile_check")
    node.create_publisher(String, "profile_check", 10).publish(String(data="x"))
    node.destroy_node()
    rclpy.shutdown()
    print("built", flush=True)
    """
)


@pytest.mark.unit
@pytest.mark.parametrize("ignore_local", [False, True])
def test_the_profile_sets_every_writers_heartbeat_and_the_hosts_participant(ignore_local):
    root = ET.fromstring(fastdds.profile(ignore_local))
    (writer,) = root.findall("dds:profiles/dds:data_writer", NS)
    assert writer.get("is_default_profile") == "true"
    period = writer.find("dds:times/dds:heartbeat_period", NS)
    assert period is not None
    seconds = int(period.findtext("dds:sec", namespaces=NS) or "")
    nanoseconds = int(period.findtext("dds:nanosec", namespaces=NS) or "")
    assert seconds + nanoseconds * 1e-9 == pytest.approx(fastdds.HEARTBEAT_PERIOD_S)
    assert 0 < fastdds.HEARTBEAT_PERIOD_S < 3.0  # Fast DDS's default: 3 s
    participants = root.findall("dds:profiles/dds:participant", NS)
    names = [p.findtext(".//dds:property/dds:name", namespaces=NS) for p in participants]
    assert names == (["fastdds.ignore_local_endpoints"] if ignore_local else [])


@pytest.mark.process
@pytest.mark.parametrize("ignore_local", [False, True])
def test_fast_dds_loads_the_profile_without_a_parser_error(tmp_path, ignore_local):
    """Fast DDS says nothing of a profile it parsed, and goes on with its defaults after an
    error it prints: a misspelt element is caught here, not by a slow run."""
    good = fastdds.write_profile(tmp_path, ignore_local)
    bad = tmp_path / "misspelt.xml"
    bad.write_text(good.read_text().replace("heartbeat_period", "heartbeat_perod"), encoding="utf-8")
    out = {}
    for name, path in (("good", good), ("bad", bad)):
        env = {**os.environ, **wiring.TRANSPORT_ENV, fastdds.PROFILE_ENV: str(path)}
        env["ROS_DOMAIN_ID"] = str(fresh_domain_id())
        run = subprocess.run(
            [sys.executable, "-c", PUBLISHER],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert run.returncode == 0, run.stderr
        assert "built" in run.stdout, run.stderr
        out[name] = run.stderr
    assert "XMLPARSER" not in out["good"], out["good"]
    assert "XMLPARSER" in out["bad"]  # the check would see a profile Fast DDS refused


@pytest.mark.unit
def test_launch_gives_its_processes_the_profile_unless_the_environment_names_one(tmp_path):
    env = wiring.with_profile({"ROS_DOMAIN_ID": "7"}, tmp_path)
    path = tmp_path / "fastdds_profile.xml"
    assert env == {"ROS_DOMAIN_ID": "7", fastdds.PROFILE_ENV: str(path)}
    assert path.read_text(encoding="utf-8") == fastdds.profile()
    own = {fastdds.PROFILE_ENV: "/etc/mine.xml"}
    assert wiring.with_profile(own, tmp_path / "elsewhere") == own  # the user's own is used as it is
    assert not (tmp_path / "elsewhere").exists()


@pytest.fixture
def ros():
    harness = RosHarness()
    yield harness
    harness.close()


@pytest.mark.ros
def test_wait_for_acks_returns_once_a_reliable_reader_has_everything(ros):
    from rclpy.node import Node

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    talker = ros.add(lambda **kw: Node("acks_talker", **kw))
    listener = ros.add(lambda **kw: Node("acks_listener", **kw))
    pub = talker.create_publisher(String, "acks", reliable)
    heard: list[str] = []
    listener.create_subscription(String, "acks", lambda msg: heard.append(msg.data), reliable)
    silent = talker.create_publisher(String, "acks_nobody_reads", reliable)
    ros.spin_until(lambda: pub.get_subscription_count() > 0, DISCOVERY_TIMEOUT, "the listener")
    for k in range(5):
        pub.publish(String(data=str(k)))
    silent.publish(String(data="to nobody"))
    assert fastdds.wait_for_acks([pub, silent], DISCOVERY_TIMEOUT) == []
    ros.spin_until(lambda: len(heard) == 5, DISCOVERY_TIMEOUT, "the five messages")
    assert heard == ["0", "1", "2", "3", "4"]
    assert fastdds.wait_for_acks([], 0.0) == []
