"""eh_msgs_py.cdr decodes what rclpy serializes, field for field, and refuses what is not a message."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState

from eh_msgs_py import conversions as conv
from eh_msgs_py.cdr import (
    CdrError,
    decode_fluid_pressure,
    decode_joint_state,
    encode_clock,
    encode_fluid_pressure,
    encode_joint_state,
)


def joint_state(
    names: list[str], position: list[float], velocity: list[float], effort: list[float]
) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = 1234
    msg.header.stamp.nanosec = 999_999_999
    msg.header.frame_id = "rig"
    msg.name = names
    msg.position = position
    msg.velocity = velocity
    msg.effort = effort
    return msg


CASES = [
    joint_state(["piston"], [0.0123], [-0.4], []),
    joint_state(["spool"], [1e-4], [], []),
    joint_state(["servovalve"], [], [], [0.0071]),
    joint_state(["r", "r_d1", "r_d2", "r_d3", "r_d4"], [0.01, 0.2, -3.0, 40.0, -5e4], [], []),
    joint_state([], [], [], []),
    joint_state(["a", "bb", "ccc"], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]),
    joint_state(["kolben-ä"], [math.nan], [math.inf], [-0.0]),
]


@pytest.mark.parametrize("msg", CASES)
def test_joint_state_matches_rclpy_serialization(msg: JointState) -> None:
    view = decode_joint_state(serialize_message(msg))
    assert (view.header.stamp.sec, view.header.stamp.nanosec) == (1234, 999_999_999)
    assert view.header.frame_id == "rig"
    assert list(view.name) == list(msg.name)
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(np.asarray(getattr(view, field)), np.asarray(getattr(msg, field)))


@pytest.mark.parametrize("msg", CASES)
def test_encoded_joint_state_is_rclpys_message_with_no_stray_bytes(msg: JointState) -> None:
    """encode_joint_state (the hosted recorder's, at publication): what rclpy decodes back to the same
    message, and exactly as long as its fields, so that a size-checking reader (rosbags) takes it; rmw's
    serializer leaves bytes after the last field, which rosbags refuses."""
    data = encode_joint_state(msg)
    back = deserialize_message(data, JointState)
    assert back.header == msg.header
    assert back.name == msg.name
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(np.asarray(getattr(back, field)), np.asarray(getattr(msg, field)))
    typestore = get_typestore(Stores.ROS2_JAZZY)
    decoded: Any = typestore.deserialize_cdr(data, "sensor_msgs/msg/JointState")
    assert list(decoded.name) == list(msg.name)
    np.testing.assert_array_equal(decoded.position, np.asarray(msg.position))
    # The encoding with its padding, and nothing after the last field: rmw's own, cut to that length.
    rmw = serialize_message(msg)
    assert len(data) <= len(rmw)
    assert repr(decode_joint_state(rmw[: len(data)])) == repr(decode_joint_state(data))  # repr: NaN too
    with pytest.raises(Exception, match="size mismatch"):
        typestore.deserialize_cdr(data + bytes(8), "sensor_msgs/msg/JointState")


def test_encoding_follows_a_change_of_shape() -> None:
    """The layouts are cached by shape: a message that changes its names or lengths is encoded anew."""
    msg = joint_state(["piston"], [0.5], [0.25], [])
    first = decode_joint_state(encode_joint_state(msg))
    msg.velocity = []
    msg.name = ["kolben"]
    msg.header.frame_id = ""
    second = decode_joint_state(encode_joint_state(msg))
    assert (first.name, first.velocity, first.header.frame_id) == (("piston",), (0.25,), "rig")
    assert (second.name, second.velocity, second.header.frame_id) == (("kolben",), (), "")


def test_fluid_pressure_matches_rclpy_serialization() -> None:
    msg = FluidPressure()
    msg.header.stamp.sec = 7
    msg.header.stamp.nanosec = 5
    msg.header.frame_id = "load cell"
    msg.fluid_pressure = -2.5e6
    msg.variance = 1e3
    view = decode_fluid_pressure(serialize_message(msg))
    assert (view.header.stamp.sec, view.header.stamp.nanosec, view.header.frame_id) == (7, 5, "load cell")
    assert (view.fluid_pressure, view.variance) == (-2.5e6, 1e3)


@pytest.mark.parametrize("frame_id", ["", "abc", "load cell", "Druck-ä"])
def test_encoded_fluid_pressure_is_rclpys_message(frame_id: str) -> None:
    """encode_fluid_pressure: the message rclpy decodes back, exactly as long as rmw's serialization."""
    msg = FluidPressure()
    msg.header.stamp.sec = 7
    msg.header.stamp.nanosec = 999_999_999
    msg.header.frame_id = frame_id
    msg.fluid_pressure = -2.5e6
    msg.variance = 1e3
    data = encode_fluid_pressure(msg)
    assert deserialize_message(data, FluidPressure) == msg
    assert len(data) == len(serialize_message(msg))
    decoded: Any = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, "sensor_msgs/msg/FluidPressure")
    assert (decoded.header.frame_id, decoded.fluid_pressure, decoded.variance) == (frame_id, -2.5e6, 1e3)


def test_encoded_clock_is_rmws_bytes() -> None:
    msg = Clock()
    msg.clock.sec = 1_700_000_000
    msg.clock.nanosec = 999_999_999
    assert encode_clock(msg) == serialize_message(msg)
    assert deserialize_message(encode_clock(msg), Clock) == msg


def _be_string(out: bytearray, text: str) -> None:
    while (len(out) - 4) % 4:
        out.append(0)
    data = text.encode() + b"\0"
    out += struct.pack(">I", len(data)) + data


def test_big_endian_encapsulation_is_read() -> None:
    # A big-endian writer (encapsulation 00 00), encoded by hand: header, names, three sequences.
    out = bytearray(b"\x00\x00\x00\x00") + struct.pack(">iI", 3, 4)
    _be_string(out, "")
    while (len(out) - 4) % 4:
        out.append(0)
    out += struct.pack(">I", 1)
    _be_string(out, "piston")
    for values in ([0.02], [0.3], []):
        while (len(out) - 4) % 4:
            out.append(0)
        out += struct.pack(">I", len(values))
        if values:
            while (len(out) - 4) % 8:
                out.append(0)
            out += struct.pack(f">{len(values)}d", *values)
    view = decode_joint_state(bytes(out))
    assert (view.header.stamp.sec, view.header.stamp.nanosec) == (3, 4)
    assert view.name == ("piston",)
    assert view.position == (0.02,)
    assert view.velocity == (0.3,)
    assert view.effort == ()


def test_every_truncation_is_refused() -> None:
    raw = serialize_message(CASES[3])
    full = decode_joint_state(raw)
    for length in range(len(raw)):
        try:
            view = decode_joint_state(raw[:length])
        except CdrError:
            continue
        # A cut inside the trailing padding or inside effort's empty tail can still be the whole message.
        assert view == full, length


def test_corrupt_bytes_raise_cdr_error_only() -> None:
    rng = np.random.default_rng(3)
    good = bytearray(serialize_message(CASES[0]))
    for _ in range(3000):
        raw = bytearray(good)
        for index in rng.integers(0, len(raw), size=int(rng.integers(1, 4))):
            raw[index] = int(rng.integers(0, 256))
        try:
            decode_joint_state(bytes(raw))
            decode_fluid_pressure(bytes(raw))
        except CdrError:
            pass
    with pytest.raises(CdrError, match="encapsulation"):
        decode_joint_state(b"\x01\x07" + bytes(good[2:]))
    with pytest.raises(CdrError):
        decode_joint_state(b"")


def test_parsers_take_raw_bytes_with_the_same_verdicts_as_messages() -> None:
    limits = conv.SensorLimits()
    parsers = (conv.parse_piston, conv.parse_spool, conv.parse_command, conv.parse_reference)
    verdicts = set()
    extra = [
        joint_state(["piston"], [0.01, 0.02], [0.1], []),
        joint_state(["piston"], [math.nan], [0.0], []),
        joint_state(["piston"], [3.0], [0.0], []),
    ]
    for msg in CASES + extra:
        for parse in parsers:
            want = parse(msg, limits)
            got = parse(serialize_message(msg), limits)
            if isinstance(want, conv.Rejection):
                assert isinstance(got, conv.Rejection)
                assert got.reason == want.reason
                verdicts.add(want.reason)
            else:
                assert got == want
                verdicts.add("accepted")
    # The cases exercise acceptance and several rejection reasons, not one path only.
    assert {"accepted", "unknown_name", "wrong_length", "non_finite", "out_of_range"} <= verdicts
    pressure = FluidPressure()
    pressure.fluid_pressure = 3e6
    assert conv.parse_load_pressure(serialize_message(pressure), limits) == conv.parse_load_pressure(
        pressure, limits
    )


@pytest.mark.parametrize(
    "parse", [conv.parse_piston, conv.parse_load_pressure, conv.parse_spool, conv.parse_reference]
)
def test_undecodable_bytes_are_malformed(parse: object) -> None:
    assert callable(parse)
    rejection = parse(b"\x00\x01\x00\x00\x01\x00", conv.SensorLimits())
    assert isinstance(rejection, conv.Rejection)
    assert rejection.reason == "malformed"
    assert "undecodable CDR" in rejection.detail
