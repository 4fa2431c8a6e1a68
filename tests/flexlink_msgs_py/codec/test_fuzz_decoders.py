"""Fuzz: the CDR decoders every node and the bag reader run on bytes from outside.

Random JointStates (hypothesis: names, frame ids, arrays with NaN and ±inf) read back
exactly from rosbags' encoding; the same bytes mutated (truncated, overwritten, a count
made huge, bytes spliced in, random bytes) give a ConversionError or a well-formed
result, never another exception (tests/fuzz_strategies.py).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py.codec import cdr
from flexlink_msgs_py.errors import ConversionError
from fuzz_strategies import FUZZ, mutated

TS = get_typestore(Stores.ROS2_KILTED)
T = TS.types
NAMES = ("joint1", "joint2")
_text = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=["Cs"]), max_size=10)
_values = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def joint_states(draw: st.DrawFn) -> tuple[bytes, tuple[int, str, tuple[str, ...], list[list[float]]]]:
    names = tuple(draw(st.lists(_text, max_size=5)))
    arrays = [
        draw(st.sampled_from([[], draw(st.lists(_values, min_size=len(names), max_size=len(names)))]))
        for _ in range(3)
    ]
    sec, nanosec = draw(st.integers(0, 2**31 - 1)), draw(st.integers(0, 10**9 - 1))
    frame = draw(_text)
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame
        ),
        name=list(names),
        position=np.array(arrays[0], dtype=float),
        velocity=np.array(arrays[1], dtype=float),
        effort=np.array(arrays[2], dtype=float),
    )
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState")), (
        sec * 10**9 + nanosec,
        frame,
        names,
        arrays,
    )


def _valid_command() -> bytes:
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=3, nanosec=5), frame_id=""
        ),
        name=list(NAMES),
        position=np.array([0.1, 0.2]),
        velocity=np.array([0.0, 0.0]),
        effort=np.array([1.5, -2.5]),
    )
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _valid_array() -> bytes:
    dim = T["std_msgs/msg/MultiArrayDimension"](label="rows", size=2, stride=2)
    msg = T["std_msgs/msg/Float64MultiArray"](
        layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=np.array([1.0, 2.0])
    )
    return bytes(TS.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


COMMAND, ARRAY = _valid_command(), _valid_array()


@FUZZ
@given(joint_states())
def test_any_joint_state_reads_back_as_rosbags_wrote_it(case):
    data, (stamp, frame, names, arrays) = case
    got = cdr.decode_joint_state(data)
    assert (got.stamp_ns, got.frame_id, got.names) == (stamp, frame, names)
    for have, want in zip((got.position, got.velocity, got.effort), arrays, strict=True):
        np.testing.assert_array_equal(have, np.array(want, dtype=float))
    series = cdr.decode_joint_states([data, data])
    assert series.names == names
    assert series.stamp_ns.tolist() == [stamp, stamp]


def _well_formed(msg: cdr.JointStateData, size: int) -> None:
    assert 0 <= msg.stamp_ns < 2**31 * 10**9
    for values in (msg.position, msg.velocity, msg.effort):
        assert values.dtype == np.float64
        assert 8 * values.size <= size  # every value came from the buffer


@FUZZ
@given(mutated(COMMAND))
def test_a_mutated_joint_state_is_a_conversion_error_or_well_formed(data):
    try:
        msg = cdr.decode_joint_state(data)
    except ConversionError:
        pass
    else:
        _well_formed(msg, len(data))
    try:
        series = cdr.decode_joint_states([COMMAND, data, COMMAND], optional=(True, True, False))
    except ConversionError:
        pass
    else:
        assert series.stamp_ns.shape == (3,)
        assert series.effort.shape == (3, len(series.names))


@FUZZ
@given(mutated(COMMAND))
def test_a_node_reading_a_mutated_command_gets_a_conversion_error_or_finite_values(data):
    reader = cdr.JointStateReader(NAMES, required=(False, False, True))
    reader.read(COMMAND)  # the fast path learns the layout first, as in a run
    try:
        sample = reader.read(data)
    except ConversionError:
        return
    assert sample.effort is not None
    assert sample.effort.shape == (2,)
    assert np.isfinite(sample.effort).all()
    for values in (sample.position, sample.velocity):
        assert values.size in (0, 2)
        assert np.isfinite(values).all()


@FUZZ
@given(mutated(ARRAY))
def test_a_mutated_float64_array_is_a_conversion_error_or_well_formed(data):
    try:
        got = cdr.decode_float64_array(data)
    except ConversionError:
        return
    assert got.data.dtype == np.float64
    assert 8 * got.data.size <= len(data)
