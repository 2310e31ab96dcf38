"""Decode the contract's sensor messages straight from their serialized CDR bytes.

A 1 kHz subscriber in rclpy pays for rclpy building a Python message object
(sensor_msgs/JointState: Header, Time, lists, ``array.array``) on top of
the DDS and executor cost. Measured here, one subscriber process taking
three 1 kHz JointState topics (EventsExecutor, medians of 3 alternating
10 s runs): 16 % of a core with ``raw=True`` and no decoding, 27 % with
message objects and no parsing, 32 % with message objects and the
contract's parsers, 27 % with ``raw=True``, this module and the same
parsers: about 19 us saved per message. So the 1 kHz nodes subscribe with
``raw=True`` and the parsers of :mod:`eh_msgs_py.conversions` decode the
bytes here into light views that expose the same attributes
(``header.stamp.sec``, ``name``, ``position``, ...); validation is unchanged.

Format: the ROS 2 default serialization (OMG CDR, XCDR1 "plain CDR"), a 4-byte
encapsulation header (``00 01`` little endian, ``00 00`` big endian, two
option bytes), then the fields in order, each primitive aligned to its size
relative to the start of the payload; a string is a uint32 length counting
its NUL terminator, then the bytes; a sequence is a uint32 count, then the
elements. Bytes that cannot be a message (truncated, wrong encapsulation,
impossible lengths, invalid UTF-8) raise :class:`CdrError`, which the
callers count as a ``malformed`` rejection. Trailing padding after the last
field is accepted (Fast DDS pads the payload).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

Buffer = bytes | bytearray | memoryview
"""What a ``raw=True`` subscription or a bag hands over."""

_ENCAPSULATIONS = {b"\x00\x01": "<", b"\x00\x00": ">"}
_MAX_STRING = 1 << 16
"""Longest frame_id or joint name accepted [bytes]; a longer length field means corrupt data."""
_MAX_COUNT = 1 << 16
"""Largest sequence count accepted; a JointState of the contract has at most five entries."""


class CdrError(ValueError):
    """The bytes are not a CDR-serialized message of the expected type."""


@dataclass(slots=True)
class StampView:
    """builtin_interfaces/Time: ``sec``, ``nanosec``."""

    sec: int
    nanosec: int


@dataclass(slots=True)
class HeaderView:
    """std_msgs/Header: ``stamp``, ``frame_id``."""

    stamp: StampView
    frame_id: str


@dataclass(slots=True)
class JointStateView:
    """sensor_msgs/JointState with the fields the parsers read."""

    header: HeaderView
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


@dataclass(slots=True)
class FluidPressureView:
    """sensor_msgs/FluidPressure: ``header``, ``fluid_pressure`` [Pa], ``variance`` [Pa^2]."""

    header: HeaderView
    fluid_pressure: float
    variance: float


class _Decoder:
    """The decoders for one byte order: precompiled structs, straight-line code (4 us a JointState)."""

    def __init__(self, order: str) -> None:
        self.order = order
        self.u32 = struct.Struct(order + "I").unpack_from
        self.head = struct.Struct(order + "iII").unpack_from
        self.f64 = struct.Struct(order + "d").unpack_from
        self.pair = struct.Struct(order + "dd").unpack_from

    def string(self, raw: Buffer, pos: int, end: int) -> tuple[str, int]:
        """The string whose uint32 length is at ``pos`` (aligned), and the position after it."""
        if pos + 4 > end:
            raise CdrError(f"truncated at byte {pos}")
        (length,) = self.u32(raw, pos)
        pos += 4
        if not 1 <= length <= _MAX_STRING or pos + length > end:
            raise CdrError(f"string length {length} at byte {pos - 4} is impossible")
        if raw[pos + length - 1] != 0:
            raise CdrError(f"string at byte {pos} has no NUL terminator")
        try:
            text = bytes(raw[pos : pos + length - 1]).decode("utf-8")
        except UnicodeDecodeError as err:
            raise CdrError(f"string at byte {pos} is not UTF-8 ({err.reason})") from None
        return text, pos + length

    def header(self, raw: Buffer, end: int) -> tuple[HeaderView, int]:
        """std_msgs/Header at the start of the payload, and the position after it."""
        if end < 16:
            raise CdrError(f"truncated: {end} bytes cannot hold a header")
        sec, nanosec, length = self.head(raw, 4)
        if not 1 <= length <= _MAX_STRING or 16 + length > end:
            raise CdrError(f"frame_id length {length} is impossible")
        if raw[15 + length] != 0:
            raise CdrError("frame_id has no NUL terminator")
        try:
            frame_id = bytes(raw[16 : 15 + length]).decode("utf-8")
        except UnicodeDecodeError as err:
            raise CdrError(f"frame_id is not UTF-8 ({err.reason})") from None
        return HeaderView(StampView(sec, nanosec), frame_id), 16 + length

    def doubles(self, raw: Buffer, pos: int, end: int) -> tuple[tuple[float, ...], int]:
        """A float64 sequence with its count at ``pos`` (4-aligned), and the position after it."""
        pos += -(pos - 4) % 4
        if pos + 4 > end:
            raise CdrError(f"truncated at byte {pos}")
        (n,) = self.u32(raw, pos)
        pos += 4
        if n == 0:
            return (), pos
        pos += -(pos - 4) % 8
        if n > _MAX_COUNT or pos + 8 * n > end:
            raise CdrError(f"sequence of {n} doubles at byte {pos} is impossible")
        return struct.unpack_from(f"{self.order}{n}d", raw, pos), pos + 8 * n

    def joint_state(self, raw: Buffer) -> JointStateView:
        end = len(raw)
        header, pos = self.header(raw, end)
        pos += -(pos - 4) % 4
        if pos + 4 > end:
            raise CdrError(f"truncated at byte {pos}")
        (count,) = self.u32(raw, pos)
        if count > _MAX_COUNT:
            raise CdrError(f"name count {count} is impossible")
        pos += 4
        names = []
        for _ in range(count):
            pos += -(pos - 4) % 4
            name, pos = self.string(raw, pos, end)
            names.append(name)
        position, pos = self.doubles(raw, pos, end)
        velocity, pos = self.doubles(raw, pos, end)
        effort, pos = self.doubles(raw, pos, end)
        return JointStateView(header, tuple(names), position, velocity, effort)

    def fluid_pressure(self, raw: Buffer) -> FluidPressureView:
        end = len(raw)
        header, pos = self.header(raw, end)
        pos += -(pos - 4) % 8
        if pos + 16 > end:
            raise CdrError(f"truncated at byte {pos}")
        pressure, variance = self.pair(raw, pos)
        return FluidPressureView(header, pressure, variance)


_DECODERS = {encapsulation: _Decoder(order) for encapsulation, order in _ENCAPSULATIONS.items()}


def _decoder(raw: Buffer) -> _Decoder:
    decoder = _DECODERS.get(bytes(raw[:2]))
    if decoder is None or len(raw) < 4:
        raise CdrError("not a CDR encapsulation (expected 00 01 or 00 00)")
    return decoder


def decode_joint_state(raw: Buffer) -> JointStateView:
    """A sensor_msgs/JointState from its serialized bytes (raises :class:`CdrError`)."""
    return _decoder(raw).joint_state(raw)


def decode_fluid_pressure(raw: Buffer) -> FluidPressureView:
    """A sensor_msgs/FluidPressure from its serialized bytes (raises :class:`CdrError`)."""
    return _decoder(raw).fluid_pressure(raw)


_LE_U32 = struct.Struct("<I")
_ENCODINGS: dict[tuple[Any, ...], tuple[struct.Struct, tuple[bytes, ...]]] = {}
"""encode_joint_state's layouts, by (frame_id, names, array lengths): the Struct and its constant parts."""


def _joint_state_layout(frame_id: str, names: tuple[str, ...], lengths: tuple[int, ...]) -> Any:
    """The little-endian layout of a JointState of this shape: a Struct whose fields are the stamp,
    constant byte blocks (lengths, counts, strings, padding) and the doubles, and those blocks."""
    fmt = ["<4siI"]
    blocks: list[bytes] = []
    block = bytearray()
    pos = 12  # after encapsulation (4) and stamp (8), counted from the buffer's start

    def pad(alignment: int) -> None:
        nonlocal pos
        gap = -(pos - 4) % alignment
        block.extend(bytes(gap))
        pos += gap

    def text(value: str) -> None:
        nonlocal pos
        pad(4)
        data = value.encode("utf-8") + b"\0"
        block.extend(_LE_U32.pack(len(data)) + data)
        pos += 4 + len(data)

    text(frame_id)
    pad(4)
    block.extend(_LE_U32.pack(len(names)))
    pos += 4
    for name in names:
        text(name)
    for count in lengths:
        pad(4)
        block.extend(_LE_U32.pack(count))
        pos += 4
        if count:
            pad(8)
            fmt.append(f"{len(block)}s{count}d")
            blocks.append(bytes(block))
            block.clear()
            pos += 8 * count
    if block:
        fmt.append(f"{len(block)}s")
        blocks.append(bytes(block))
    return struct.Struct("".join(fmt)), tuple(blocks)


_CLOCK = struct.Struct("<4siI")


def encode_clock(msg: Any) -> bytes:
    """The serialized bytes (little-endian CDR) of a rosgraph_msgs/Clock: rmw's, at a fifth of the cost."""
    clock = msg.clock
    return _CLOCK.pack(b"\x00\x01\x00\x00", clock.sec, clock.nanosec)


_PRESSURE_LAYOUTS: dict[str, struct.Struct] = {}
"""encode_fluid_pressure's layouts, by frame_id."""


def encode_fluid_pressure(msg: Any) -> bytes:
    """The serialized bytes (little-endian CDR) of a sensor_msgs/FluidPressure, padding zeroed: a
    third of ``serialize_message``'s cost, the same bytes but for the padding."""
    header = msg.header
    frame_id = header.frame_id
    text = frame_id.encode("utf-8") + b"\0"
    packer = _PRESSURE_LAYOUTS.get(frame_id)
    if packer is None:
        if len(_PRESSURE_LAYOUTS) > 64:
            _PRESSURE_LAYOUTS.clear()
        gap = -(12 + len(text)) % 8  # the doubles are 8-aligned from the payload's start (byte 4)
        packer = _PRESSURE_LAYOUTS[frame_id] = struct.Struct(f"<4siII{len(text)}s{gap}xdd")
    stamp = header.stamp
    return packer.pack(
        b"\x00\x01\x00\x00", stamp.sec, stamp.nanosec, len(text), text, msg.fluid_pressure, msg.variance
    )


def encode_joint_state(msg: Any) -> bytes:
    """The serialized bytes (little-endian CDR) of a sensor_msgs/JointState or a view of one.

    The same fields as rclpy's ``serialize_message``, padding zeroed, and no bytes after the last
    field: rmw's serializer leaves 4-8 bytes of whatever its buffer held after it (76 bytes for a
    72-byte joint_states message, 68 for a 60-byte command), which a bag reader that checks sizes
    (rosbags) refuses. Layouts are cached by shape, so a 1 kHz
    publisher pays one ``struct.pack`` (a third of ``serialize_message``'s cost).
    """
    header = msg.header
    position, velocity, effort = msg.position, msg.velocity, msg.effort
    key = (header.frame_id, tuple(msg.name), len(position), len(velocity), len(effort))
    layout = _ENCODINGS.get(key)
    if layout is None:
        if len(_ENCODINGS) > 64:
            _ENCODINGS.clear()
        layout = _ENCODINGS[key] = _joint_state_layout(key[0], key[1], key[2:])
    packer, blocks = layout
    stamp = header.stamp
    values: list[Any] = [b"\x00\x01\x00\x00", stamp.sec, stamp.nanosec]
    arrays = [a for a in (position, velocity, effort) if len(a)]
    for index, block in enumerate(blocks):
        values.append(block)
        if index < len(arrays):
            values.extend(arrays[index])
    return packer.pack(*values)
