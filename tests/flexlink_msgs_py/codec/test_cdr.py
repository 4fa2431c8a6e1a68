"""The numpy CDR codec against rclpy's own (de)serialisation and rosbags' CDR writer.

Random messages (seeded): 0..16 names, unicode names, arrays of 0..16 values each with
NaN and ±inf among them, frame ids. rclpy leaves CDR padding uninitialised and reports a
few bytes of slack after the last field, so its bytes are compared with ours everywhere
but at the padding, up to the end of ours; rosbags writes zero padding and no slack, so
its bytes must equal ours exactly.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from flexlink_msgs_py.codec import cdr, convert
from flexlink_msgs_py.errors import ConversionError

TYPESTORE = get_typestore(Stores.ROS2_KILTED)
ALPHABET = [*"abcxyz_019", "é", "θ", "ü", "日", "🙂"]
SPECIALS = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e308, 5e-324])


def random_text(rng: np.random.Generator, longest: int) -> str:
    return "".join(rng.choice(ALPHABET, size=int(rng.integers(0, longest + 1))))


def random_values(rng: np.random.Generator, size: int) -> np.ndarray:
    values = rng.normal(size=size) * 10.0 ** rng.integers(-5, 6, size=size)
    special = rng.random(size) < 0.15
    values[special] = rng.choice(SPECIALS, size=int(special.sum()))
    return values


def random_joint_state(rng: np.random.Generator) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = int(rng.integers(0, 2**31))
    msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
    msg.header.frame_id = random_text(rng, 12)
    msg.name = [random_text(rng, 10) for _ in range(int(rng.integers(0, 17)))]
    msg.position = random_values(rng, int(rng.integers(0, 17))).tolist()
    msg.velocity = random_values(rng, int(rng.integers(0, 17))).tolist()
    msg.effort = random_values(rng, int(rng.integers(0, 17))).tolist()
    return msg


def stamp_ns(msg: JointState) -> int:
    return int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)


def same_values(a: object, b: object) -> bool:
    return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True))


def same_joint_state(a: JointState, b: JointState) -> bool:
    return (
        a.header == b.header
        and list(a.name) == list(b.name)
        and all(same_values(getattr(a, f), getattr(b, f)) for f in ("position", "velocity", "effort"))
    )


def assert_bytes_match_rclpy(ours: bytes, pads: list[int], theirs: bytes) -> None:
    assert len(theirs) >= len(ours)
    mask = np.ones(len(ours), dtype=bool)
    mask[pads] = False
    mine, rclpy_bytes = np.frombuffer(ours, np.uint8), np.frombuffer(theirs[: len(ours)], np.uint8)
    assert np.array_equal(mine[mask], rclpy_bytes[mask])


def encode(msg: JointState) -> tuple[bytes, list[int]]:
    w = cdr._joint_state_writer(
        stamp_ns(msg), msg.name, msg.position, msg.velocity, msg.effort, msg.header.frame_id
    )
    return bytes(w.buf), w.pads


@pytest.mark.parametrize("seed", range(4))
def test_joint_state_equals_rclpy_and_rosbags(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(100):
        msg = random_joint_state(rng)
        ours, pads = encode(msg)
        assert_bytes_match_rclpy(ours, pads, serialize_message(msg))
        assert same_joint_state(deserialize_message(ours, JointState), msg)
        canonical = TYPESTORE.serialize_cdr(
            TYPESTORE.deserialize_cdr(ours, "sensor_msgs/msg/JointState"), "sensor_msgs/msg/JointState"
        )
        assert bytes(canonical) == ours
        got = cdr.decode_joint_state(serialize_message(msg))
        assert got.stamp_ns == stamp_ns(msg)
        assert got.frame_id == msg.header.frame_id
        assert list(got.names) == list(msg.name)
        assert all(same_values(getattr(got, f), getattr(msg, f)) for f in ("position", "velocity", "effort"))


@pytest.mark.parametrize("seed", range(2))
def test_float64_array_equals_rclpy_and_rosbags(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for _ in range(100):
        msg = Float64MultiArray()
        msg.layout.dim = [
            MultiArrayDimension(
                label=random_text(rng, 8), size=int(rng.integers(0, 99)), stride=int(rng.integers(0, 99))
            )
            for _ in range(int(rng.integers(0, 4)))
        ]
        msg.layout.data_offset = int(rng.integers(0, 5))
        msg.data = random_values(rng, int(rng.integers(0, 17))).tolist()
        dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
        w = cdr._float64_array_writer(msg.data, dims, msg.layout.data_offset)
        ours = bytes(w.buf)
        assert_bytes_match_rclpy(ours, w.pads, serialize_message(msg))
        back = deserialize_message(ours, Float64MultiArray)
        assert back.layout == msg.layout
        assert same_values(back.data, msg.data)
        typename = "std_msgs/msg/Float64MultiArray"
        assert bytes(TYPESTORE.serialize_cdr(TYPESTORE.deserialize_cdr(ours, typename), typename)) == ours
        got = cdr.decode_float64_array(serialize_message(msg))
        assert list(got.dims) == dims
        assert got.data_offset == msg.layout.data_offset
        assert same_values(got.data, msg.data)


@pytest.mark.parametrize("arrays", [(True, True, False), (True, True, True), (False, False, True)])
def test_template_encoder_equals_the_general_one(arrays: tuple[bool, bool, bool]) -> None:
    rng = np.random.default_rng(7)
    names = [f"joint{i + 1}" for i in range(5)]
    encoder = cdr.JointStateEncoder(names, arrays, frame_id="base")
    for _ in range(20):
        values = [rng.normal(size=5) for _ in range(3)]
        stamp = int(rng.integers(0, 2**31 * 10**9))
        filled = [v if a else np.empty(0) for v, a in zip(values, arrays, strict=True)]
        assert encoder.encode(stamp, *values) == cdr.encode_joint_state(
            stamp, names, *filled, frame_id="base"
        )
    short = [np.zeros(4) if a else np.zeros(5) for a in arrays]
    with pytest.raises(ConversionError, match="values for 5 names"):
        encoder.encode(0, *short)


@pytest.mark.parametrize("arrays", [(True, True, False), (True, True, True)])
def test_carried_values_read_as_the_parsed_bytes_bit_for_bit(arrays: tuple[bool, bool, bool]) -> None:
    """What the host's nodes read (the values an encoder carries) equals what parsing the
    bytes gives, and the bytes are the plain encoder's."""
    rng = np.random.default_rng(11)
    names = ["joint1", "joint2", "joint3"]
    plain = cdr.JointStateEncoder(names, arrays)
    carrying = cdr.JointStateEncoder(names, arrays, carry=True)
    reader = cdr.JointStateReader(names)
    for _ in range(20):
        values = [rng.normal(size=3) * 10.0 ** rng.integers(-300, 300) for _ in range(3)]
        stamp = int(rng.integers(0, 2**31 * 10**9))
        data = carrying.encode(stamp, *values)
        assert isinstance(data, cdr.Encoded)
        assert bytes(data) == plain.encode(stamp, *values)
        carried, parsed = reader.read(data), reader.read(bytes(data))
        assert carried is data.sample
        assert carried.stamp_ns == parsed.stamp_ns == stamp
        for a, b in zip(
            (carried.position, carried.velocity, carried.effort),
            (parsed.position, parsed.velocity, parsed.effort),
            strict=True,
        ):
            assert (a is None) == (b is None)
            if a is not None:
                assert a.tobytes() == b.tobytes()  # bit for bit
    values = [np.array([0.0, np.nan, 1.0])] * 3
    with pytest.raises(ConversionError, match="non-finite"):
        reader.read(carrying.encode(0, *values))  # carried or parsed, the same rule
    # other names, or a required array the message lacks: parsed as any message
    other = cdr.JointStateReader(["joint3", "joint1"])
    got = other.read(carrying.encode(5, *[np.array([1.0, 2.0, 3.0])] * 3))
    assert got.position.tolist() == [3.0, 1.0]
    if not arrays[2]:
        wants_effort = cdr.JointStateReader(names, required=(True, True, True))
        with pytest.raises(ConversionError, match="effort"):
            wants_effort.read(carrying.encode(5, np.ones(3), np.ones(3)))


def test_reader_orders_by_name_and_takes_the_fast_path_only_when_the_layout_holds() -> None:
    names = ["joint1", "joint2", "joint3"]
    reader = cdr.JointStateReader(names, required=(True, True, True))
    pos, vel, eff = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7.0, 8.0, 9.0])
    for frame_id in ("", "base", "", "a_much_longer_frame"):  # the layout changes, then back
        got = reader.read(cdr.encode_joint_state(11, names, pos, vel, eff, frame_id=frame_id))
        assert got.stamp_ns == 11
        assert np.array_equal(got.position, pos)
        assert np.array_equal(got.effort, eff)
        shuffled = cdr.encode_joint_state(12, names[::-1], pos[::-1], vel[::-1], eff[::-1], frame_id)
        got = reader.read(shuffled)
        assert got.stamp_ns == 12
        assert np.array_equal(got.velocity, vel)
        extra = cdr.encode_joint_state(13, [*names, "other"], [*pos, 0.0], [*vel, 0.0], [*eff, 0.0])
        assert np.array_equal(reader.read(extra).position, pos)
    # a value that is not finite is rejected on the fast path as on the slow one
    bad = pos.copy()
    bad[1] = np.nan
    for _ in range(2):
        with pytest.raises(ConversionError, match="position"):
            reader.read(cdr.encode_joint_state(14, names, bad, vel, eff))
    optional = cdr.JointStateReader(names, required=(False, False, True))
    got = optional.read(cdr.encode_joint_state(15, names, effort=eff))
    assert got.position.size == 0
    assert got.velocity.size == 0
    assert np.array_equal(got.effort, eff)


@pytest.mark.parametrize(
    ("names", "arrays", "match"),
    [
        (["joint1", "joint2"], ([1.0, 2.0], [1.0, 2.0], [1.0, 2.0]), "missing names"),
        (["joint1", "joint1", "joint3"], ([1.0] * 3, [1.0] * 3, [1.0] * 3), "duplicate names"),
        (["joint1", "joint2", "joint3"], ([1.0] * 2, [1.0] * 3, [1.0] * 3), "3 names but 2 position"),
        (["joint1", "joint2", "joint3"], ([1.0] * 3, [1.0] * 3, []), "effort is required"),
        (["joint1", "joint2", "joint3"], ([1.0] * 3, [np.inf] * 3, [1.0] * 3), "velocity"),
    ],
)
def test_reader_rejects(names: list[str], arrays: tuple[list[float], ...], match: str) -> None:
    reader = cdr.JointStateReader(["joint1", "joint2", "joint3"], required=(True, True, True))
    with pytest.raises(ConversionError, match=match):
        reader.read(cdr.encode_joint_state(1, names, *arrays))


def test_malformed_buffers_raise_conversion_errors_only() -> None:
    """Every truncation and random corruption of valid messages either decodes or raises
    ConversionError: never another exception."""
    rng = np.random.default_rng(3)
    names = ["joint1", "joint2"]
    reader = cdr.JointStateReader(names, required=(True, True, False))
    valid = cdr.encode_joint_state(5, names, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0], frame_id="f")
    reader.read(valid)  # learn the layout: corrupt buffers then hit the fast path too
    array = cdr.encode_float64_array([1.0, 2.0], [("x", 2, 2)])
    decoders = [cdr.decode_joint_state, reader.read]
    cases: list[tuple[bytes, list]] = [(valid, decoders), (array, [cdr.decode_float64_array])]
    for buf, fns in cases:
        corrupted = [buf[:cut] for cut in range(len(buf))]
        for _ in range(300):
            b = bytearray(buf)
            for i in rng.integers(0, len(b), size=int(rng.integers(1, 4))):
                b[i] = int(rng.integers(0, 256))
            corrupted.append(bytes(b))
        for broken in corrupted:
            for fn in fns:
                with contextlib.suppress(ConversionError):
                    fn(broken)
    for fn in decoders:
        for broken, match in [
            (b"", "encapsulation"),
            (b"\x00\x00\x00\x00" + valid[4:], "encapsulation"),  # big endian
            (valid[:-3], "truncated"),
        ]:
            with pytest.raises(ConversionError, match=match):
                fn(broken)
    too_late = bytearray(valid)
    too_late[8:12] = (10**9).to_bytes(4, "little")
    with pytest.raises(ConversionError, match="nanosec"):
        cdr.decode_joint_state(bytes(too_late))
    with pytest.raises(ConversionError, match="nanosec"):
        reader.read(bytes(too_late))
    for stamp in (-1, 2**31 * 10**9):
        with pytest.raises(ConversionError, match="negative or beyond"):
            cdr.encode_joint_state(stamp, names)
        with pytest.raises(ConversionError, match="negative or beyond"):
            cdr.JointStateEncoder(names).encode(stamp, np.zeros(2), np.zeros(2))


@pytest.mark.parametrize("kind", ["point", "wrench"])
def test_stamped_vectors_equal_rclpy_and_rosbags(kind: str) -> None:
    rng = np.random.default_rng(300 if kind == "point" else 301)
    cls, count, typename = (
        (PointStamped, 3, "geometry_msgs/msg/PointStamped")
        if kind == "point"
        else (WrenchStamped, 6, "geometry_msgs/msg/WrenchStamped")
    )
    for _ in range(60):
        frame_id = random_text(rng, 12)
        encoder = cdr.StampedVectorEncoder(frame_id, count)
        values = random_values(rng, int(rng.integers(0, count + 1)))
        stamp = int(rng.integers(0, 2**31)) * 10**9 + int(rng.integers(0, 10**9))
        ours = encoder.encode(stamp, values)
        msg = cls()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        msg.header.frame_id = frame_id
        full = np.zeros(count)
        full[: values.size] = values
        fields = [msg.point] if kind == "point" else [msg.wrench.force, msg.wrench.torque]
        for i, vector in enumerate(fields):
            vector.x, vector.y, vector.z = (float(v) for v in full[3 * i : 3 * i + 3])
        assert_bytes_match_rclpy(ours, encoder.pads, serialize_message(msg))
        back = deserialize_message(ours, cls)
        assert back.header == msg.header
        assert bytes(TYPESTORE.serialize_cdr(TYPESTORE.deserialize_cdr(ours, typename), typename)) == ours
    with pytest.raises(ConversionError, match="values for"):
        cdr.StampedVectorEncoder("base", 3).encode(0, np.zeros(4))


def test_clock_equals_rclpy() -> None:
    for stamp in (0, 1, 999_999_999, 10**9, 1_797_316_611_068_904_749):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(stamp, 10**9)
        assert cdr.encode_clock(stamp) == serialize_message(msg)[:12]
        assert deserialize_message(cdr.encode_clock(stamp), Clock) == msg
    with pytest.raises(ConversionError):
        cdr.encode_clock(-1)


def test_the_covariance_template_equals_the_message() -> None:
    rng = np.random.default_rng(302)
    labels = ["theta1", "theta2", "v1_1", "d1"]
    encoder = cdr.Float64ArrayEncoder(convert.covariance_dims(labels), 16)
    for _ in range(20):
        P = rng.normal(size=(4, 4))
        msg = convert.covariance_array(P, labels)
        ours = encoder.encode(P)
        assert_bytes_match_rclpy(ours, encoder.pads, serialize_message(msg))
        back = deserialize_message(ours, Float64MultiArray)
        assert back.layout == msg.layout
        assert same_values(back.data, msg.data)
    with pytest.raises(ConversionError, match="15 values for an array of 16"):
        encoder.encode(np.zeros(15))


def test_a_recorded_topic_decodes_at_once_as_message_by_message() -> None:
    """The joined-buffer fast path (one layout) and the fallback (layouts differ) give the
    arrays decode_joint_state gives each message, NaN and inf kept."""
    rng = np.random.default_rng(303)
    names = ["theta1", "theta2", "v1_1"]
    same = [
        cdr.encode_joint_state(
            int(rng.integers(0, 2**40)), names, random_values(rng, 3), random_values(rng, 3)
        )
        for _ in range(50)
    ]
    other = cdr.encode_joint_state(7, names, np.ones(3), np.ones(3), frame_id="base")  # a longer frame id
    mixed = [*same[:10], other, *same[10:]]
    for buffers in (same, mixed):
        series = cdr.decode_joint_states(buffers)
        one_by_one = [cdr.decode_joint_state(b) for b in buffers]
        assert series.names == tuple(names)
        assert series.stamp_ns.tolist() == [m.stamp_ns for m in one_by_one]
        assert same_values(series.position, np.array([m.position for m in one_by_one]))
        assert same_values(series.velocity, np.array([m.velocity for m in one_by_one]))
        assert series.effort.shape == (len(buffers), 0)


def test_a_topic_of_several_publishers_decodes_with_nan_rows_where_an_optional_array_is_absent() -> None:
    """joint_command from the suite's controller (the reference in position and velocity)
    and from a sender of effort only: the reference is NaN in the second one's rows."""
    names = ["joint1", "joint2"]
    ours = [cdr.encode_joint_state(k, names, [0.1 * k, 0.2], [1.0, 0.0], [1.0, 2.0]) for k in range(3)]
    theirs = cdr.encode_joint_state(9, names, [], [], [3.0, -3.0])
    series = cdr.decode_joint_states([ours[0], theirs, *ours[1:]], optional=(True, True, False))
    assert series.stamp_ns.tolist() == [0, 9, 1, 2]
    assert same_values(series.position, np.array([[0.0, 0.2], [np.nan] * 2, [0.1, 0.2], [0.2, 0.2]]))
    assert same_values(series.velocity, np.array([[1.0, 0.0], [np.nan] * 2, [1.0, 0.0], [1.0, 0.0]]))
    assert same_values(series.effort, np.array([[1.0, 2.0], [3.0, -3.0], [1.0, 2.0], [1.0, 2.0]]))
    only_theirs = cdr.decode_joint_states([theirs, theirs], optional=(True, True, False))
    assert only_theirs.position.shape == (2, 0)
    with pytest.raises(ConversionError, match="array sizes changed"):  # effort is not optional
        cdr.decode_joint_states(
            [ours[0], cdr.encode_joint_state(1, names, [0, 0], [0, 0])], (True, True, False)
        )
    with pytest.raises(ConversionError, match="array sizes changed"):  # nor anything by default
        cdr.decode_joint_states([ours[0], theirs])


@pytest.mark.parametrize(
    ("buffers", "match"),
    [
        ([], "no JointState messages"),
        (
            [cdr.encode_joint_state(0, ["a"], [1.0], [1.0]), cdr.encode_joint_state(1, ["b"], [1.0], [1.0])],
            "names changed",
        ),
        (
            [cdr.encode_joint_state(0, ["a"], [1.0], [1.0]), cdr.encode_joint_state(1, ["a"], [1.0], [])],
            "array sizes changed",
        ),
        ([cdr.encode_joint_state(0, ["a", "b"], [1.0], [])], "2 names but arrays of"),
        ([b"\x00\x01\x00\x00\x01"], "truncated CDR buffer"),
    ],
)
def test_a_recorded_topic_that_is_not_one_series_is_refused(buffers: list[bytes], match: str) -> None:
    with pytest.raises(ConversionError, match=match):
        cdr.decode_joint_states(buffers)
