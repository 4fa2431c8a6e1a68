"""Fuzz: the bag reader, and the report's metrics, on broken bags.

A small valid lockstep bag (0.2 s at 200 Hz: true state, measurements, commands,
diagnostics, the experiment in its metadata) has its MCAP file or its ``metadata.yaml``
mutated (tests/fuzz_strategies.py), or is not a bag at all (a file, an empty directory,
a binary metadata file). Each case is read into metrics (and into an identification's measurements), or is a
:class:`BagError` (``report.py``: one line, exit 2), never another exception.
"""

from __future__ import annotations

import functools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from flexlink_control.studies.report import compute_metrics, describe
from flexlink_msgs_py.bag.measurements import read_measurements
from flexlink_msgs_py.bag.reader import BagError, read_run
from flexlink_msgs_py.errors import FlexlinkError
from fuzz_strategies import FUZZ, mutated

TS = get_typestore(Stores.ROS2_KILTED)
T = TS.types
NAMES = ["joint1", "joint2", "link1_mode1", "link2_mode1"]


def _joint_state(t: float, names: list[str], values: list[float], effort: list[float] = ()) -> bytes:
    ns = round(t * 1e9)
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
        ),
        name=names,
        position=np.array(values, dtype=float),
        velocity=np.zeros(len(values)),
        effort=np.array(effort, dtype=float),
    )
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


@functools.cache
def valid_bag() -> Path:
    """The bag every case starts from (written once per test process)."""
    path = Path(tempfile.mkdtemp(prefix="flexlink_fuzz_")) / "bag"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    spec = {"name": "fuzz", "preset": "book", "setpoint": [0.5, -0.25], "controller": {"name": "energy"}}
    writer.set_custom_data("flexlink/experiment", yaml.safe_dump({**spec, "mode": "lockstep"}))
    kinds = {
        "/sim/true_state": "sensor_msgs/msg/JointState",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/joint_command": "sensor_msgs/msg/JointState",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    conns = {topic: writer.add_connection(topic, kind, typestore=TS) for topic, kind in kinds.items()}
    for k in range(41):
        t = 0.005 * k
        theta = [0.5 * (1 - np.exp(-t / 0.05)), -0.25 * (1 - np.exp(-t / 0.05))]
        log = round(t * 1e9)
        writer.write(conns["/sim/true_state"], log, _joint_state(t, NAMES, [*theta, 0.01, -0.01]))
        writer.write(conns["/joint_states"], log, _joint_state(t, NAMES[:2], theta, [0.1, 0.2]))
        writer.write(conns["/joint_command"], log, _joint_state(t, NAMES[:2], [], [0.1, 0.2]))
        if k % 20 == 0:
            status = T["diagnostic_msgs/msg/DiagnosticStatus"](
                level=0, name="/simulator", message="running", hardware_id="book", values=[]
            )
            array = T["diagnostic_msgs/msg/DiagnosticArray"](
                header=T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=log), frame_id=""
                ),
                status=[status],
            )
            writer.write(
                conns["/diagnostics"],
                log,
                bytes(TS.serialize_cdr(array, "diagnostic_msgs/msg/DiagnosticArray")),
            )
    writer.close()
    return path


def _storage(bag: Path) -> Path:
    (storage,) = bag.glob("*.mcap")
    return storage


def _read_into_metrics(bag: Path) -> None:
    """What report.py does before its figures; a BagError (or describe's own error on a
    bad experiment) is its one line and exit 2."""
    said = ""
    try:
        compute_metrics(describe(read_run(bag, measurements=True)))
    except FlexlinkError as exc:
        said = str(exc).strip()
    assert "\n" not in said, said
    said = ""
    try:  # what identify.py reads of it
        read_measurements(bag)
    except FlexlinkError as exc:
        said = str(exc).strip()
    assert "\n" not in said, said


def test_the_valid_bag_reads():
    run = read_run(valid_bag(), measurements=True)
    assert run.true_state.t.size == 41
    assert run.skipped == []


@settings(FUZZ, max_examples=100)
@given(st.data())
def test_a_bag_with_its_storage_mutated_is_read_or_a_bag_error(data):
    original = _storage(valid_bag()).read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        shutil.copytree(valid_bag(), bag)
        _storage(bag).write_bytes(data.draw(mutated(original)))
        _read_into_metrics(bag)


@settings(FUZZ, max_examples=100)
@given(st.data())
def test_a_bag_with_its_metadata_mutated_is_read_or_a_bag_error(data):
    original = (valid_bag() / "metadata.yaml").read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        shutil.copytree(valid_bag(), bag)
        (bag / "metadata.yaml").write_bytes(data.draw(mutated(original)))
        _read_into_metrics(bag)


@pytest.mark.parametrize("make", ["a_file", "empty_dir", "binary_metadata", "metadata_dir", "no_storage"])
def test_what_is_not_a_bag_is_a_bag_error(tmp_path, make):
    bag = tmp_path / "bag"
    if make == "a_file":
        bag.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    elif make == "empty_dir":
        bag.mkdir()
    else:
        shutil.copytree(valid_bag(), bag)
        if make == "binary_metadata":
            (bag / "metadata.yaml").write_bytes(bytes(range(256)))
        elif make == "metadata_dir":
            (bag / "metadata.yaml").unlink()
            (bag / "metadata.yaml").mkdir()
        else:
            _storage(bag).unlink()
    with pytest.raises(BagError) as caught:
        read_run(bag)
    assert "\n" not in str(caught.value)
