"""A numpy CDR codec for the hot topics (pure: no ROS import).

rclpy turns every received message into Python objects and every published one back:
~85 µs of the ~234 µs a 1 kHz JointState costs a receiving process here
(docs/performance.md). The hot topics (joint_states, strain, state_estimate,
joint_command, effort_controller/commands) are therefore received with ``raw=True``
and published as bytes, read and written here.

The wire format is plain CDR (XCDR1), little endian, as rmw_fastrtps writes it: a
4-byte encapsulation header ``00 01 00 00``, then the fields in order, each primitive
aligned to its size counted from the end of the header, a string as a uint32 length
(with the NUL) and the bytes with the NUL, a sequence as a uint32 count and the
elements. Padding is written as zeros. (rclpy's ``serialize_message`` leaves padding
uninitialised and may report a few bytes of slack after the last field; readers must
not depend on either, and these do not.)

The message types:

* ``sensor_msgs/msg/JointState``: :func:`encode_joint_state` / :func:`decode_joint_state`
  for any message, :func:`decode_joint_states` for a recorded topic at once;
  :class:`JointStateEncoder` writes a fixed layout (names, frame id and which arrays are
  known once, the values change) into a template, and :class:`JointStateReader` reads
  the arrays of the expected names, with a fast path when the names arrive as encoded
  at start-up. An encoder made with ``carry=True`` returns :class:`Encoded` bytes that
  also carry the values they encode: a reader of the same names in the same process (the
  real-time host's nodes, :mod:`flexlink_msgs_py.runtime.hosting`) takes those instead of
  parsing, the same float64 values bit for bit, checked as a parsed message is.
* ``std_msgs/msg/Float64MultiArray``: :func:`encode_float64_array` /
  :func:`decode_float64_array`, and :class:`Float64ArrayEncoder` for a fixed layout.
* written only: ``geometry_msgs/msg/PointStamped`` and ``WrenchStamped``
  (:class:`StampedVectorEncoder`) and ``rosgraph_msgs/msg/Clock`` (:func:`encode_clock`),
  which the simulator publishes every step.

A malformed buffer (short, bad header, a length beyond the end, a string without its
NUL or not UTF-8, ``nanosec`` ≥ 10⁹) raises :class:`~flexlink_msgs_py.errors.ConversionError`,
like a message with the wrong names or non-finite values: the nodes count and report
it, never apply it.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexlink_msgs_py.errors import ConversionError

__all__ = [
    "ENCAPSULATION",
    "Encoded",
    "Float64Array",
    "Float64ArrayEncoder",
    "JointSample",
    "JointStateData",
    "JointStateEncoder",
    "JointStateReader",
    "JointStateSeries",
    "StampedVectorEncoder",
    "decode_float64_array",
    "decode_joint_state",
    "decode_joint_states",
    "encode_clock",
    "encode_float64_array",
    "encode_joint_state",
    "leading_stamp_ns",
]

FloatArray = NDArray[np.float64]

#: CDR, little endian, no options
ENCAPSULATION = b"\x00\x01\x00\x00"
_HEADER = 4  # alignment counts from here
_NS = 1_000_000_000
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F8 = np.dtype("<f8")
_ARRAYS = ("position", "velocity", "effort")
_MAX_SEQUENCE = 1 << 24  # far beyond any arm; a count above it is a corrupt buffer


def leading_stamp_ns(data: bytes | bytearray | memoryview) -> int:
    """The stamp [ns] of a little-endian CDR message that begins with a builtin Time (a
    ``std_msgs/Header``, or ``rosgraph_msgs/Clock``).

    Raises:
        struct.error: the buffer is shorter than the encapsulation and a Time."""
    sec, nanosec = _STAMP.unpack_from(data, _HEADER)
    return int(sec) * _NS + int(nanosec)


def _stamp(stamp_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of builtin_interfaces/Time; sec is an int32."""
    sec, nanosec = divmod(int(stamp_ns), _NS)
    if not 0 <= sec < 2**31:
        raise ConversionError(f"time {stamp_ns} ns is negative or beyond an int32 of seconds")
    return sec, nanosec


def _pad(offset: int, size: int) -> int:
    """Padding before a primitive of ``size`` bytes at absolute ``offset``."""
    return -(offset - _HEADER) % size


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)
        self.pads: list[int] = []  # where padding went (the tests compare the rest with rclpy)

    def align(self, size: int) -> None:
        pad = _pad(len(self.buf), size)
        self.pads.extend(range(len(self.buf), len(self.buf) + pad))
        self.buf += bytes(pad)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += _U32.pack(value)

    def string(self, text: str) -> None:
        data = text.encode("utf-8")
        if b"\x00" in data:
            raise ConversionError(f"a CDR string cannot hold NUL: {text!r}")
        self.u32(len(data) + 1)
        self.buf += data + b"\x00"

    def doubles(self, values: FloatArray) -> tuple[int, int]:
        """A float64 sequence; returns where its values start and how many there are."""
        self.u32(values.size)
        if values.size:
            self.align(8)
        start = len(self.buf)
        self.buf += np.ascontiguousarray(values, dtype=_F8).tobytes()
        return start, values.size


class _Reader:
    def __init__(self, buf: bytes | bytearray | memoryview):
        self.buf = bytes(buf)
        if len(self.buf) < _HEADER or self.buf[:2] != ENCAPSULATION[:2]:
            raise ConversionError("not a little-endian CDR buffer (bad encapsulation header)")
        self.pos = _HEADER

    def _need(self, size: int) -> None:
        if self.pos + size > len(self.buf):
            have = len(self.buf)
            raise ConversionError(f"truncated CDR buffer: need {size} bytes at {self.pos}, have {have}")

    def align(self, size: int) -> None:
        self.pos += _pad(self.pos, size)

    def u32(self) -> int:
        self.align(4)
        self._need(4)
        (value,) = _U32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return int(value)

    def count(self) -> int:
        value = self.u32()
        if value > _MAX_SEQUENCE:
            raise ConversionError(f"sequence length {value} in a corrupt buffer")
        return value

    def stamp(self) -> int:
        self._need(8)
        sec, nanosec = _STAMP.unpack_from(self.buf, self.pos)
        self.pos += 8
        if nanosec >= _NS:
            raise ConversionError(f"stamp nanosec {nanosec} >= 1e9")
        return int(sec) * _NS + int(nanosec)

    def string(self) -> str:
        size = self.u32()
        if size == 0:
            raise ConversionError("CDR string of length 0 (no NUL)")
        self._need(size)
        raw = self.buf[self.pos : self.pos + size]
        self.pos += size
        if raw[-1] != 0 or b"\x00" in raw[:-1]:
            raise ConversionError("CDR string without its terminating NUL")
        try:
            return raw[:-1].decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConversionError(f"CDR string is not UTF-8: {exc}") from None

    def doubles(self) -> FloatArray:
        size = self.count()
        if size:
            self.align(8)
        self._need(8 * size)
        values = np.frombuffer(self.buf, dtype=_F8, count=size, offset=self.pos)
        self.pos += 8 * size
        return values.copy()


# -- sensor_msgs/JointState -------------------------------------------------------------------


@dataclass(frozen=True)
class JointStateData:
    """A JointState as arrays. Shapes: position, velocity, effort ``(k,)`` each, with k
    anything (the message does not tie them to the names)."""

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray


def encode_joint_state(
    stamp_ns: int,
    names: Sequence[str],
    position: FloatArray | Sequence[float] = (),
    velocity: FloatArray | Sequence[float] = (),
    effort: FloatArray | Sequence[float] = (),
    frame_id: str = "",
) -> bytes:
    """Any JointState, serialised. ``stamp_ns`` ≥ 0 [ns]."""
    return bytes(_joint_state_writer(stamp_ns, names, position, velocity, effort, frame_id).buf)


def _joint_state_writer(
    stamp_ns: int,
    names: Sequence[str],
    position: FloatArray | Sequence[float],
    velocity: FloatArray | Sequence[float],
    effort: FloatArray | Sequence[float],
    frame_id: str,
) -> _Writer:
    w = _Writer()
    w.buf += _STAMP.pack(*_stamp(stamp_ns))
    w.string(frame_id)
    w.u32(len(names))
    for name in names:
        w.string(name)
    for values in (position, velocity, effort):
        w.doubles(np.asarray(values, dtype=float).ravel())
    return w


def decode_joint_state(buf: bytes | bytearray | memoryview) -> JointStateData:
    """Any serialised JointState. Raises ConversionError on a malformed buffer."""
    r = _Reader(buf)
    stamp = r.stamp()
    frame_id = r.string()
    names = tuple(r.string() for _ in range(r.count()))
    position, velocity, effort = r.doubles(), r.doubles(), r.doubles()
    return JointStateData(stamp, frame_id, names, position, velocity, effort)


@dataclass(frozen=True)
class JointStateSeries:
    """Many JointStates of one topic as arrays: ``stamp_ns`` ``(k,)`` int64 and position,
    velocity, effort ``(k, m)`` each (``(k, 0)`` where the messages leave one empty);
    every message has the same ``names``."""

    stamp_ns: NDArray[np.int64]
    names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray


def decode_joint_states(
    buffers: Sequence[bytes | bytearray | memoryview],
    optional: tuple[bool, bool, bool] = (False, False, False),
) -> JointStateSeries:
    """Decode many serialised JointStates of one topic at once (a recorded bag).

    When every buffer has the first one's layout (the same length, frame id, names and
    array counts: what a flexlink node publishes), all values are read with one numpy
    view of the joined buffers; otherwise message by message. Values are taken as they
    are (NaN and inf included). An array marked ``optional`` (position, velocity, effort)
    may be empty in some messages and full in others (a topic with several publishers):
    it is full in the series, NaN in the rows of the messages without it.

    Raises:
        ConversionError: no buffers, a malformed buffer, names that change between
            messages, or arrays that are neither empty nor one value per name, or that
            change between empty and full without being ``optional``.
    """
    if not buffers:
        raise ConversionError("no JointState messages")
    datas = [bytes(b) for b in buffers]
    first = decode_joint_state(datas[0])
    m = len(first.names)
    sizes = (first.position.size, first.velocity.size, first.effort.size)
    if any(size not in (0, m) for size in sizes):
        raise ConversionError(f"{m} names but arrays of {sizes} values")
    length = len(datas[0])
    slots = _joint_state_slots(datas[0])
    if all(len(d) == length for d in datas):
        rows = np.frombuffer(b"".join(datas), dtype=np.uint8).reshape(len(datas), length)
        fixed = np.ones(length, dtype=bool)
        fixed[_HEADER : _HEADER + 8] = False  # the stamp
        for start, count in slots:
            fixed[start : start + 8 * count] = False
        if np.array_equal(rows[:, fixed], np.broadcast_to(rows[0, fixed], (len(datas), int(fixed.sum())))):
            sec = rows[:, _HEADER : _HEADER + 4].copy().view("<i4").ravel().astype(np.int64)
            nanosec = rows[:, _HEADER + 4 : _HEADER + 8].copy().view("<u4").ravel().astype(np.int64)
            if np.any(nanosec >= _NS):
                raise ConversionError("stamp nanosec >= 1e9")
            arrays = [
                rows[:, start : start + 8 * count].copy().view(_F8).reshape(len(datas), count)
                for start, count in slots
            ]
            return JointStateSeries(sec * _NS + nanosec, first.names, *arrays)
    decoded = [first, *(decode_joint_state(d) for d in datas[1:])]
    full = [size == m for size in sizes]
    for msg in decoded:
        if msg.names != first.names:
            raise ConversionError(f"names changed within the topic: {first.names} then {msg.names}")
        got = (msg.position.size, msg.velocity.size, msg.effort.size)
        for j, size in enumerate(got):
            if size not in (0, m):
                raise ConversionError(f"{m} names but arrays of {got} values")
            if size != sizes[j] and not optional[j]:
                raise ConversionError(f"array sizes changed within the topic: {sizes} then {got}")
            full[j] = full[j] or size == m
    stamps = np.array([msg.stamp_ns for msg in decoded], dtype=np.int64)
    columns = []
    for j, attr in enumerate(("position", "velocity", "effort")):
        out = np.full((len(decoded), m if full[j] else 0), np.nan)
        for row, msg in enumerate(decoded):
            values = getattr(msg, attr)
            if values.size:
                out[row] = values
        columns.append(out)
    return JointStateSeries(stamps, first.names, *columns)


def _joint_state_slots(data: bytes) -> list[tuple[int, int]]:
    """(offset, count) of position, velocity and effort in the JointState ``data``."""
    r = _Reader(data)
    r.stamp()
    r.string()
    for _ in range(r.count()):
        r.string()
    slots = []
    for _ in _ARRAYS:
        count = r.u32()
        if count:
            r.align(8)
        slots.append((r.pos, count))
        r.pos += 8 * count
    return slots


class JointStateEncoder:
    """JointStates of fixed names and frame id, written into a template: per message
    only the stamp and the values are copied.

    Args:
        names: one entry per joint (or coordinate, or gauge).
        arrays: which of position, velocity, effort are filled (the others are empty).
        frame_id: header frame id.
    """

    def __init__(
        self,
        names: Sequence[str],
        arrays: tuple[bool, bool, bool] = (True, True, False),
        frame_id: str = "",
        carry: bool = False,
    ):
        self.names = tuple(names)
        self.arrays = arrays
        self.carry = carry  # return Encoded bytes, with the values
        n = len(self.names)
        w = _Writer()
        w.buf += bytes(8)
        w.string(frame_id)
        w.u32(n)
        for name in self.names:
            w.string(name)
        self._slots: list[tuple[int, int] | None] = []
        for filled in arrays:
            slot = w.doubles(np.zeros(n if filled else 0))
            self._slots.append(slot if filled and n else None)
        self._template = w.buf
        self.size = len(w.buf)

    def encode(
        self,
        stamp_ns: int,
        position: FloatArray | None = None,
        velocity: FloatArray | None = None,
        effort: FloatArray | None = None,
    ) -> bytes:
        """The message with these values, each ``(len(names),)`` where ``arrays`` says it
        is filled (ignored otherwise)."""
        buf = self._template
        _STAMP.pack_into(buf, _HEADER, *_stamp(stamp_ns))
        carried: list[FloatArray | None] = []
        for slot, values in zip(self._slots, (position, velocity, effort), strict=True):
            if slot is None:
                carried.append(None)
                continue
            data = np.array(values, dtype=_F8) if self.carry else np.ascontiguousarray(values, dtype=_F8)
            if data.shape != (slot[1],):
                raise ConversionError(f"{data.size} values for {slot[1]} names")
            buf[slot[0] : slot[0] + 8 * slot[1]] = data.tobytes()
            carried.append(data)
        if not self.carry:
            return bytes(buf)
        out = Encoded(buf)
        out.names = self.names
        out.sample = _sample(stamp_ns, carried)
        return out


class Encoded(bytes):
    """A serialised JointState that also carries its values (an encoder's ``carry``).
    Every reader of it in the process gets the same arrays: readers do not write into
    what they read (not marked read-only: numba compiles another specialisation of every
    kernel for read-only arrays, and calls it slower). The lockstep bags of the host
    equal the processes form's, where each reader has its own copy (tests/scripts/test_host.py).

    Attributes:
        names: the names, in the message's order.
        sample: the values, as :class:`JointStateReader` would read them back.
    """

    names: tuple[str, ...]
    sample: JointSample


@dataclass(frozen=True)
class JointSample:
    """The arrays of the expected names, in their order (what :class:`JointStateReader`
    and :func:`flexlink_msgs_py.codec.convert.read_joint_state` return).

    Attributes:
        stamp_ns: header stamp [ns].
        position, velocity: shape ``(len(names),)``; ``(0,)`` where the message left an
            optional one empty.
        effort: shape ``(len(names),)``, or ``None`` when the message has none.
    """

    stamp_ns: int
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray | None


class JointStateReader:
    """Reads a serialised JointState into the arrays of ``names`` (by name, whatever
    their order in the message). Each array must be empty or have one finite value per
    message name; the ``required`` ones must be there.

    Args:
        names: the names wanted, in the order wanted.
        required: which of position, velocity, effort must be present.
        exact: the message may name nothing else (a command: ``joint3`` sent to a 2-joint
            arm is a sender built for another arm, not extra data to skip).
    """

    def __init__(
        self,
        names: Sequence[str],
        required: tuple[bool, bool, bool] = (True, True, False),
        exact: bool = False,
    ):
        self.names = tuple(names)
        self.required = required
        self.exact = exact
        w = _Writer()
        w.u32(len(self.names))
        for name in self.names:
            w.string(name)
        self._names_block = bytes(w.buf[_HEADER:])  # position independent: starts 4-aligned
        self._layout: _Layout | None = None

    def read(self, buf: bytes | bytearray | memoryview) -> JointSample:
        if type(buf) is Encoded and buf.names == self.names:  # from this process: not parsed again
            carried = buf.sample
            given = (carried.position, carried.velocity, carried.effort)
            present = [a is not None and a.size > 0 for a in given]
            if all(p or not r for p, r in zip(present, self.required, strict=True)):
                _check_finite([a if p else None for a, p in zip(given, present, strict=True)])
                return carried
        data = bytes(buf)
        fast = self._layout
        if fast is not None and len(data) >= fast.end and all(data.startswith(b, at) for at, b in fast.fixed):
            # the layout of the last message (the same frame id, names as encoded, the same
            # array counts): only the stamp and the values differ
            sec, nanosec = _STAMP.unpack_from(data, _HEADER)
            if nanosec >= _NS:
                raise ConversionError(f"stamp nanosec {nanosec} >= 1e9")
            arrays = [
                None if slot is None else np.frombuffer(data, _F8, slot[1], slot[0]).copy()
                for slot in fast.slots
            ]
            _check_finite(arrays)
            return _sample(int(sec) * _NS + int(nanosec), arrays)
        return self._read_any(data)

    def _read_any(self, data: bytes) -> JointSample:
        r = _Reader(data)
        stamp = r.stamp()
        frame = r.u32()  # the frame id: skipped, but checked
        r._need(frame)
        nul_at = r.pos + frame - 1
        if frame == 0 or r.buf[nul_at] != 0:
            raise ConversionError("CDR string without its terminating NUL")
        r.pos += frame
        r.align(4)
        order: list[int] | None = None
        if r.buf.startswith(self._names_block, r.pos):
            r.pos += len(self._names_block)
            count = len(self.names)
        else:  # another order, or other names: decode them
            got = [r.string() for _ in range(r.count())]
            order = _order(got, self.names)
            count = len(got)
            if self.exact and count != len(self.names):
                extra = [n for n in got if n not in self.names]
                raise ConversionError(f"names {extra} are not joints of this arm ({list(self.names)})")
        arrays: list[FloatArray | None] = []
        slots: list[tuple[int, int] | None] = []
        for label, required in zip(_ARRAYS, self.required, strict=True):
            values = r.doubles()
            slots.append((r.pos - 8 * values.size, values.size) if values.size else None)
            if values.size == 0:
                if required:
                    raise ConversionError(f"{label} is required")
                arrays.append(None)
                continue
            if values.size != count:
                raise ConversionError(f"{count} names but {values.size} {label} values")
            if order is not None:
                values = values[order]
            arrays.append(values)
        _check_finite(arrays)
        if order is None:  # remember the layout: the next message likely has it too
            fixed, at = [(0, data[:2])], _HEADER + 8
            for slot in slots:
                if slot is not None:
                    fixed.append((at, data[at : slot[0]]))
                    at = slot[0] + 8 * slot[1]
            fixed.append((at, data[at : r.pos]))
            self._layout = _Layout(tuple(fixed), tuple(slots), r.pos)
        return _sample(stamp, arrays)


@dataclass(frozen=True)
class _Layout:
    """A JointState's layout: the bytes that are not the stamp or values (``fixed``, as
    (offset, bytes): the header, frame id, names and array counts), where the values sit
    (``slots``: offset and count, None for an empty array) and where it ends."""

    fixed: tuple[tuple[int, bytes], ...]
    slots: tuple[tuple[int, int] | None, ...]
    end: int


_EMPTY = np.empty(0)
_EMPTY.setflags(write=False)


def _sample(stamp: int, arrays: list[FloatArray | None]) -> JointSample:
    position, velocity, effort = arrays
    return JointSample(
        stamp, _EMPTY if position is None else position, _EMPTY if velocity is None else velocity, effort
    )


def _check_finite(arrays: Sequence[FloatArray | None]) -> None:
    bad = [
        label for label, a in zip(_ARRAYS, arrays, strict=True) if a is not None and not np.isfinite(a).all()
    ]
    if bad:
        raise ConversionError(f"{', '.join(bad)} contain(s) non-finite values")


def _order(got: Sequence[str], expected: Sequence[str]) -> list[int]:
    """Indices into ``got`` that give ``expected``."""
    if len(set(got)) != len(got):
        raise ConversionError(f"duplicate names in {list(got)}")
    index = {n: i for i, n in enumerate(got)}
    missing = [n for n in expected if n not in index]
    if missing:
        raise ConversionError(f"missing names {missing} (got {list(got)})")
    return [index[n] for n in expected]


# -- a Header and fixed float64 fields: geometry_msgs PointStamped, WrenchStamped; Clock ------


class StampedVectorEncoder:
    """Messages that are a ``std_msgs/Header`` of one frame id and then ``count`` float64
    fields, written into a template: ``geometry_msgs/PointStamped`` (3: x, y, z) and
    ``geometry_msgs/WrenchStamped`` (6: force x, y, z, torque x, y, z)."""

    def __init__(self, frame_id: str, count: int):
        w = _Writer()
        w.buf += bytes(8)
        w.string(frame_id)
        w.align(8)
        self._start = len(w.buf)
        w.buf += bytes(8 * count)
        self._template = w.buf
        self.pads = list(w.pads)
        self.count = count

    def encode(self, stamp_ns: int, values: FloatArray | Sequence[float]) -> bytes:
        """The message with the first ``len(values)`` fields set, the rest zero."""
        buf = self._template
        _STAMP.pack_into(buf, _HEADER, *_stamp(stamp_ns))
        data = np.zeros(self.count)
        given = np.asarray(values, dtype=_F8).ravel()
        if given.size > self.count:
            raise ConversionError(f"{given.size} values for {self.count} fields")
        data[: given.size] = given
        buf[self._start :] = data.tobytes()
        return bytes(buf)


def encode_clock(stamp_ns: int) -> bytes:
    """A ``rosgraph_msgs/Clock``."""
    return ENCAPSULATION + _STAMP.pack(*_stamp(stamp_ns))


# -- std_msgs/Float64MultiArray ---------------------------------------------------------------


@dataclass(frozen=True)
class Float64Array:
    """A Float64MultiArray: ``dims`` as (label, size, stride), ``data`` ``(k,)``."""

    dims: tuple[tuple[str, int, int], ...]
    data_offset: int
    data: FloatArray


def encode_float64_array(
    data: FloatArray | Sequence[float],
    dims: Sequence[tuple[str, int, int]] = (),
    data_offset: int = 0,
) -> bytes:
    """A Float64MultiArray (the ros2_control effort command has no dims)."""
    return bytes(_float64_array_writer(data, dims, data_offset).buf)


class Float64ArrayEncoder:
    """Float64MultiArrays of a fixed layout and size, written into a template (the
    estimator's covariance: 4N² doubles per step)."""

    def __init__(self, dims: Sequence[tuple[str, int, int]], size: int, data_offset: int = 0):
        w = _float64_array_writer(np.zeros(size), dims, data_offset)
        self._template = w.buf
        self._start = len(w.buf) - 8 * size
        self.pads = list(w.pads)
        self.size = size

    def encode(self, data: FloatArray) -> bytes:
        """The message with ``data`` (``size`` values, any shape, row-major)."""
        values = np.ascontiguousarray(data, dtype=_F8).ravel()
        if values.size != self.size:
            raise ConversionError(f"{values.size} values for an array of {self.size}")
        buf = self._template
        buf[self._start :] = values.tobytes()
        return bytes(buf)


def _float64_array_writer(
    data: FloatArray | Sequence[float], dims: Sequence[tuple[str, int, int]], data_offset: int
) -> _Writer:
    w = _Writer()
    w.u32(len(dims))
    for label, size, stride in dims:
        w.string(label)
        w.u32(size)
        w.u32(stride)
    w.u32(data_offset)
    w.doubles(np.asarray(data, dtype=float).ravel())
    return w


def decode_float64_array(buf: bytes | bytearray | memoryview) -> Float64Array:
    """Any serialised Float64MultiArray. Raises ConversionError on a malformed buffer."""
    r = _Reader(buf)
    dims = []
    for _ in range(r.count()):
        label = r.string()
        dims.append((label, r.u32(), r.u32()))
    offset = r.u32()
    return Float64Array(tuple(dims), offset, r.doubles())
