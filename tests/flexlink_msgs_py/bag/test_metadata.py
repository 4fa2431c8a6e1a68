"""The experiment a bag's metadata carries reads back as it was written."""

from __future__ import annotations

import numpy as np
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py.bag.reader import EXPERIMENT_KEY, read_run

TS = get_typestore(Stores.ROS2_KILTED)
TOPICS = ("/sim/true_state", "/joint_command")
T = TS.types


def _state(ns: int) -> bytes:
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
        ),
        name=["joint1", "joint2"],
        position=np.zeros(2),
        velocity=np.zeros(2),
        effort=np.zeros(0),
    )
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_the_experiment_in_the_metadata_is_read_as_pyyaml_wrote_it(tmp_path):
    """The launcher writes it with PyYAML's safe_dump, which leaves ``y`` and ``1e5``
    unquoted (strings to YAML 1.1) and writes None as ``null``: read by the rules of a ROS
    parameter file they would come back as True, 100000.0 and "null"."""
    experiment = {"name": "y", "tag": "1e5", "duration": None, "setpoint": [0.5, -0.25], "mode": "lockstep"}
    path = tmp_path / "bag"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    writer.set_custom_data(EXPERIMENT_KEY, yaml.safe_dump(experiment))
    conns = [writer.add_connection(t, "sensor_msgs/msg/JointState", typestore=TS) for t in TOPICS]
    for k in range(3):
        for conn in conns:
            writer.write(conn, k * 1_000_000, _state(k * 1_000_000))
    writer.close()
    assert read_run(path).experiment == experiment
