"""Both bag readers pair a real-time command with the sample it answers although the controller's
float seconds moved its stamp by up to ~120 ns (issue 30: a ros2_control run's report said 0.17 mm RMS
where the controller's log said 0.072 mm; 42 % of the rows had taken the sample a period older)."""

from __future__ import annotations

import numpy as np

from eh_bag.align import STAMP_TOLERANCE_NS, latest_at
from eh_bag.bagread import Series
from eh_bag.stream import _Stream
from eh_msgs_py import conversions as conv
from eh_msgs_py.samples import Command

EPOCH_NS = 1_797_881_423_152_375_990
"""A sample stamp of a real-time run (the stand-in's, 2026-12-21): seconds since 1970."""


def _command_stamp_ns(sample_ns: int) -> int:
    """The stamp the controller gives its command: the sample's, parsed to float seconds, in the
    command message (eh_msgs_py.conversions, as the controller publishes it)."""
    stamp = conv.command_msg(Command(sample_ns * 1e-9, 0.0)).header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def test_epoch_stamps_move_through_float_seconds_by_less_than_the_tolerance() -> None:
    samples = EPOCH_NS + np.arange(2000) * 1_000_000
    moved = np.array([_command_stamp_ns(int(s)) for s in samples]) - samples
    # The rounding this guards against happens, in both directions, and stays within the tolerance.
    assert (moved < 0).any()
    assert (moved > 0).any()
    assert np.abs(moved).max() < STAMP_TOLERANCE_NS < 1_000_000 // 100


def test_a_command_stamped_just_before_its_sample_takes_that_sample() -> None:
    origin = EPOCH_NS
    samples = EPOCH_NS + np.arange(200, dtype=np.int64) * 1_000_000
    commands = np.array([_command_stamp_ns(int(s)) for s in samples])
    x1 = np.arange(200, dtype=float)
    series = Series(
        ((samples - origin) * 1e-9).astype(np.float64),
        np.zeros(200, dtype=np.int64),
        {"x1": x1, "x2": np.zeros(200)},
    )
    # The batch reader (eh-bag report, replay): stamps [s] since the origin.
    index = latest_at(series, (commands - origin) * 1e-9)
    assert (index == np.arange(200)).all(), np.flatnonzero(index != np.arange(200))[:5]
    # The streaming reader: stamps [ns] since the origin.
    stream = _Stream(1)
    stream.add(samples - origin, x1[:, None])
    rows, exact = stream.take(commands - origin)
    assert (rows[:, 0] == x1).all(), np.flatnonzero(rows[:, 0] != x1)[:5]
    assert (exact == 1.0).all()
    # A command between samples (no sample for its stamp) still takes the older one.
    later = latest_at(series, ((samples[:-1] - origin + 500_000) * 1e-9).astype(np.float64))
    assert (later == np.arange(199)).all()
