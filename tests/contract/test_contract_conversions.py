"""Conversions of the contract: round trips, every rejection reason, rosbags-like objects, loop stats."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import pytest

from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.samples import Command, ReferenceSample
from eh_msgs_py.topics import REFERENCE_NAMES
from eh_msgs_py.validation import RejectionCounter

LIMITS = conv.SensorLimits()


def _joint(names: list[str], stamp: float = 1.5, **arrays: list[Any]) -> Any:
    """A JointState-shaped plain object (as rosbags deserialises one)."""
    sec, nanosec = divmod(round(stamp * 1e9), 1_000_000_000)
    header = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec))
    return SimpleNamespace(
        header=header,
        name=names,
        position=arrays.get("position", []),
        velocity=arrays.get("velocity", []),
        effort=arrays.get("effort", []),
    )


def test_round_trips_through_ros_messages() -> None:
    piston = conv.PistonSample(12.000000001, 0.0123, -0.4)
    assert conv.parse_piston(conv.piston_msg(piston), LIMITS) == piston
    spool = conv.SpoolSample(3.25, 1e-3, None)
    assert conv.parse_spool(conv.spool_msg(spool), LIMITS) == spool
    pressure = conv.PressureSample(3.25, -2.5e6)
    assert conv.parse_load_pressure(conv.load_pressure_msg(pressure), LIMITS) == pressure
    reference = ReferenceSample(0.5, 0.01, 0.2, -3.0, 40.0, -500.0)
    assert conv.parse_reference(conv.reference_msg(reference), LIMITS) == reference
    command = Command(0.001, 0.004)
    assert conv.parse_command(conv.command_msg(command), LIMITS) == command
    assert conv.stamp_to_seconds(conv.clock_msg(7.25).clock) == 7.25


def test_reused_message_is_refilled() -> None:
    msg = conv.piston_msg(conv.PistonSample(1.0, 0.1, 0.2))
    again = conv.piston_msg(conv.PistonSample(2.0, 0.3, 0.4), msg)
    assert again is msg
    assert conv.parse_piston(msg, LIMITS) == conv.PistonSample(2.0, 0.3, 0.4)


def test_piston_without_velocity_sensor_round_trips_and_gives_nan_x2() -> None:
    # A rig without a velocity sensor publishes an empty velocity[]; the controller estimates x2.
    sample = conv.PistonSample(2.0, 0.3, None)
    msg = conv.piston_msg(sample)
    assert list(msg.velocity) == []
    assert conv.parse_piston(msg, LIMITS) == sample
    m = conv.combine_measurement(sample, conv.PressureSample(2.0, 1e5), conv.SpoolSample(2.0, 1e-4, None))
    assert math.isnan(m.piston_velocity)
    assert m.piston_position == 0.3


@pytest.mark.parametrize(
    ("msg", "reason"),
    [
        (_joint(["piston"], position=[math.nan], velocity=[0.0]), "non_finite"),
        (_joint(["piston"], position=[0.0], velocity=[math.inf]), "non_finite"),
        (_joint(["rod"], position=[0.0], velocity=[0.0]), "unknown_name"),
        (_joint(["piston", "spool"], position=[0.0, 0.0], velocity=[0.0, 0.0]), "unknown_name"),
        (_joint(["piston"], position=[0.0, 1.0], velocity=[0.0]), "wrong_length"),
        (_joint(["piston"], position=[0.0], velocity=[0.0, 1.0]), "wrong_length"),
        (_joint(["piston"], position=[0.6], velocity=[0.0]), "out_of_range"),
        (_joint(["piston"], position=["x"], velocity=[0.0]), "malformed"),
        (SimpleNamespace(name=["piston"], position=[0.0], velocity=[0.0]), "malformed"),
    ],
)
def test_piston_rejections(msg: Any, reason: str) -> None:
    parsed = conv.parse_piston(msg, LIMITS)
    assert isinstance(parsed, conv.Rejection)
    assert parsed.reason == reason
    assert parsed.reason in conv.REJECTION_REASONS


def test_stamp_window_rejects_future_and_far_past() -> None:
    msg = _joint(["piston"], stamp=10.0, position=[0.0], velocity=[0.0])
    ahead = conv.parse_piston(msg, LIMITS, conv.StampWindow(now=9.0, max_age=1.0, max_lead=0.002))
    assert isinstance(ahead, conv.Rejection)
    assert ahead.reason == "future_stamp"
    old = conv.parse_piston(msg, LIMITS, conv.StampWindow(now=20.0, max_age=1.0, max_lead=0.002))
    assert isinstance(old, conv.Rejection)
    assert old.reason == "old_stamp"
    fine = conv.parse_piston(msg, LIMITS, conv.StampWindow(now=10.001, max_age=1.0, max_lead=0.002))
    assert isinstance(fine, conv.PistonSample)


def test_other_topics_reject_bad_values() -> None:
    pressure = SimpleNamespace(header=_joint([]).header, fluid_pressure=math.nan)
    assert getattr(conv.parse_load_pressure(pressure, LIMITS), "reason", None) == "non_finite"
    pressure.fluid_pressure = 3.0e7
    assert getattr(conv.parse_load_pressure(pressure, LIMITS), "reason", None) == "out_of_range"
    short = _joint(list(REFERENCE_NAMES), position=[0.0, 0.0, 0.0, 0.0])
    assert getattr(conv.parse_reference(short, LIMITS), "reason", None) == "wrong_length"
    command = _joint(["servovalve"], effort=[math.nan])
    assert getattr(conv.parse_command(command, LIMITS), "reason", None) == "non_finite"
    spool = _joint(["spool"], position=[0.001], velocity=[])
    assert conv.parse_spool(spool, LIMITS) == conv.SpoolSample(1.5, 0.001, None)


def test_measurement_takes_the_oldest_stamp() -> None:
    m = conv.combine_measurement(
        conv.PistonSample(2.0, 0.01, 0.1), conv.PressureSample(1.999, 1e5), conv.SpoolSample(2.0, 1e-4, None)
    )
    assert m.stamp == 1.999
    assert (m.piston_position, m.piston_velocity, m.load_pressure, m.spool_position) == (0.01, 0.1, 1e5, 1e-4)


def test_rejection_counter_and_diagnostics_round_trip() -> None:
    counter = RejectionCounter()
    counter.add("joint_states", conv.Rejection("non_finite", "x"))
    counter.add("joint_states", conv.Rejection("non_finite", "x"))
    recent, values = counter.window()
    assert recent == 2
    assert values == {"rejected.joint_states.non_finite": 2, diag.KEY_REJECTED_TOTAL: 2}
    assert counter.window()[0] == 0
    stats = diag.LoopStats(1e-3)
    for k, start in enumerate((0.0, 0.001, 0.0025, 0.0035)):
        stats.tick(start, 1e-4 * (k + 1))
    stats.latency(2e-4)
    window = stats.window()
    assert window[diag.KEY_TICKS] == 4
    assert window[diag.KEY_PERIOD_MEAN] == pytest.approx(0.0035 / 3)
    assert window[diag.KEY_JITTER_MAX] == pytest.approx(0.0005)
    assert window[diag.KEY_MISSED] == 0
    status = diag.make_status(diag.CONTROLLER_STATUS, diag.ERROR, "safe command", {**window, **values})
    (parsed,) = diag.parse_diagnostics(diag.make_array(1.0, [status]))
    assert parsed.level == diag.ERROR
    assert parsed.number(diag.KEY_PERIOD_MEAN) == window[diag.KEY_PERIOD_MEAN]
    assert parsed.number("rejected.joint_states.non_finite") == 2
    # A late tick counts as missed in real time; in lockstep (no deadlines) nothing does.
    for deadlines, missed in ((True, 1), (False, 0)):
        late = diag.LoopStats(1e-3, deadlines=deadlines)
        for start in (0.0, 0.001, 0.003):
            late.tick(start, 1e-4)
        assert late.window()[diag.KEY_MISSED] == missed
        assert late.missed_total == missed
