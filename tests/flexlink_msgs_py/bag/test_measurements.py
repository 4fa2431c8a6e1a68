"""The sensors of a bag for an identification: times, joints with the torque applied,
strain joined by stamp; a lockstep re-send read once; a real arm's bag (no metadata,
wall stamps) read from its first stamp; a bag without what a fit needs refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py.bag.measurements import read_measurements
from flexlink_msgs_py.bag.reader import BagError, MissingTopicsError

TS = get_typestore(Stores.ROS2_KILTED)
T = TS.types
JOINT_STATE = "sensor_msgs/msg/JointState"


def joint_state(ns: int, names: list[str], position, velocity, effort=()) -> bytes:
    msg = T[JOINT_STATE](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
        ),
        name=names,
        position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float),
        effort=np.array(effort, dtype=float),
    )
    return bytes(TS.serialize_cdr(msg, JOINT_STATE))


def write_bag(
    path: Path,
    steps: int = 20,
    origin_ns: int = 0,
    lockstep: bool = True,
    effort: bool = True,
    strain_skip: int | None = None,
    resend: int | None = None,
    joints: bool = True,
) -> Path:
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    if lockstep:
        spec = {
            "name": "id",
            "preset": "deluca",
            "mode": "lockstep",
            "simulator": {"gauge_positions": [0.1, 0.0]},
        }
        writer.set_custom_data("flexlink/experiment", yaml.safe_dump(spec))
    js = writer.add_connection("/joint_states", JOINT_STATE, typestore=TS)
    st = writer.add_connection("/strain", JOINT_STATE, typestore=TS)
    other = writer.add_connection("/sim/true_state", JOINT_STATE, typestore=TS)
    for k in range(steps):
        ns = origin_ns + k * 1_000_000
        names = ["joint1", "joint2"]
        body = joint_state(
            ns, names, [0.1 * k, -0.1 * k], [1.0, -1.0], [0.01 * k, 0.02 * k] if effort else []
        )
        if joints:
            writer.write(js, ns + 10, body)
            if k == resend:
                writer.write(js, ns + 20, body)
        if k != strain_skip:
            writer.write(
                st, ns + 5, joint_state(ns, ["link1_gauge1", "link2_gauge1"], [0.5 * k, 0.2], [0.0, 0.0])
            )
        writer.write(other, ns + 1, joint_state(ns, names, [0.0, 0.0], [0.0, 0.0]))
    writer.close()
    return path


def test_a_lockstep_bag_gives_the_joints_the_torques_and_the_strain(tmp_path):
    m = read_measurements(write_bag(tmp_path / "bag", strain_skip=4, resend=7))
    assert m.time_base == "sim"
    np.testing.assert_allclose(m.t, np.arange(20) * 1e-3, atol=1e-15)  # the re-send read once
    assert m.joint_names == ("joint1", "joint2")
    np.testing.assert_allclose(m.position[:, 0], 0.1 * np.arange(20))
    np.testing.assert_allclose(m.effort[:, 1], 0.02 * np.arange(20))
    assert m.gauge_names == ("link1_gauge1", "link2_gauge1")
    assert m.strain is not None
    np.testing.assert_allclose(m.strain[5, 0], 2.5)
    assert np.isnan(m.strain[4]).all()
    assert np.isfinite(np.delete(m.strain, 4, axis=0)).all()
    assert m.experiment["simulator"]["gauge_positions"] == [0.1, 0.0]


def test_a_real_arms_bag_counts_from_its_first_stamp(tmp_path):
    m = read_measurements(write_bag(tmp_path / "bag", origin_ns=1_798_000_000_123_000_000, lockstep=False))
    assert m.time_base == "wall"
    assert m.experiment == {}
    np.testing.assert_allclose(m.t, np.arange(20) * 1e-3, atol=1e-9)


def test_a_bag_without_what_a_fit_needs_is_refused(tmp_path):
    with pytest.raises(MissingTopicsError, match="joint_states effort"):
        read_measurements(write_bag(tmp_path / "a", effort=False))
    with pytest.raises(
        MissingTopicsError, match="missing topic\\(s\\) joint_states \\(present: sim/true_state, strain\\)"
    ):
        read_measurements(write_bag(tmp_path / "b", joints=False))
    with pytest.raises(BagError, match="not a rosbag2 directory"):
        read_measurements(tmp_path / "nothing")
    (tmp_path / "c").mkdir()
    with pytest.raises(BagError, match="cannot read the bag"):
        read_measurements(tmp_path / "c")
