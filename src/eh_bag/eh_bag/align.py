"""Align the recorded streams of a run on the controller's ticks, in ``eh-sim``'s columns.

One row per servovalve command (the first one of each stamp: the lockstep
controller re-sends a command when the simulator repeats a step). The
command's ``header.stamp`` is the stamp of the data it answers, so each row
takes, from every other stream, the newest sample stamped at or before it
(within :data:`STAMP_TOLERANCE_NS`): in lockstep mode that is exactly the
sample the controller used (all stamped t_k); in real time it is the newest
one published by then.

The tolerance: the controller carries a stamp as float seconds, and a real-time stamp (seconds since
1970, about 1.8e9 s) has a float resolution of 238 ns, so a command's stamp comes out up to about
120 ns off the sample it answers, in half the periods below it (measured on a ros2_control run,
2026-12-21: 42 % of the rows took the sample a period older than the controller's, 0.17 mm RMS
against the controller log's 0.07 mm).

Columns (:data:`CSV_COLUMNS`, those of ``eh-sim --csv``): t [s], r [m],
r_d1..r_d4 [m/s^k], x1 [m], x2 [m/s], x3 [Pa], x4 [m], x5 [m/s], u [-].
``t`` is sim time in lockstep bags (as in ``eh-sim``); in real-time bags
it is the steady-clock stamp minus the first command's. ``x5`` is the
spool velocity when the spool topic carries one, NaN otherwise (a hardware
driver that does not measure it); a stream that is missing from the bag
gives a NaN column.
"""

from __future__ import annotations

import math

import numpy as np

from eh_bag.bagread import FloatArray, RunData, Series
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics as contract

CSV_COLUMNS = ("t", "r", "r_d1", "r_d2", "r_d3", "r_d4", "x1", "x2", "x3", "x4", "x5", "u")
"""Columns of the CSV export; the same as ``eh_controller.core.closed_loop.CSV_COLUMNS`` (tested)."""

_SOURCES = {
    contract.REFERENCE.name: contract.REFERENCE_NAMES,
    contract.JOINT_STATES.name: ("x1", "x2"),
    contract.LOAD_PRESSURE.name: ("x3",),
    contract.SPOOL.name: ("x4", "x5"),
}


def run_mode(run: RunData) -> str:
    """``lockstep`` or ``realtime`` as the controller reported it; else guessed from /clock."""
    mode = run.latest_value(diag.KEY_MODE)
    if mode:
        return mode
    return "lockstep" if run.topic_counts.get(contract.CLOCK.name, 0) else "realtime"


def _unique_by_stamp(series: Series) -> tuple[FloatArray, np.ndarray]:
    """Sorted distinct stamps and, for each, the index of its first sample."""
    stamps, first = np.unique(series.stamp, return_index=True)
    return stamps, first


STAMP_TOLERANCE_NS = 1000
"""A sample stamped up to this much after a command's stamp [ns] is the one the command answers (the
float-seconds rounding of real-time stamps, module docstring; a thousandth of the period)."""


def latest_at(series: Series, ticks: FloatArray) -> np.ndarray:
    """For each tick stamp, the index into ``series`` of its newest sample stamped <= the tick (within
    :data:`STAMP_TOLERANCE_NS`; -1: none)."""
    stamps, first = _unique_by_stamp(series)
    position = np.searchsorted(stamps, ticks + STAMP_TOLERANCE_NS * 1e-9, side="right") - 1
    return np.where(position >= 0, first[np.clip(position, 0, None)], -1)


def command_ticks(run: RunData) -> tuple[FloatArray, FloatArray]:
    """(stamps [s], u [-]) of the distinct commands in stamp order (empty when no command was recorded)."""
    command = run.series.get(contract.SERVOVALVE_COMMAND.name)
    if command is None or not len(command):
        return np.empty(0), np.empty(0)
    stamps, first = _unique_by_stamp(command)
    return stamps, command.values["u"][first]


def stamp_origin(run: RunData, stamps: FloatArray) -> float:
    """The stamp [s] the run's times ``t`` count from, for its command ``stamps``: 0 in lockstep (sim
    time), the first command's in real time."""
    return 0.0 if run_mode(run) == "lockstep" or not stamps.size else float(stamps[0])


def align(run: RunData) -> dict[str, FloatArray]:
    """The aligned trace: :data:`CSV_COLUMNS` plus ``stamp`` (the commands' stamps [s])."""
    stamps, u = command_ticks(run)
    origin = stamp_origin(run, stamps)
    columns: dict[str, FloatArray] = {"stamp": stamps, "t": stamps - origin, "u": u}
    for topic, names in _SOURCES.items():
        series = run.series.get(topic)
        if series is None or not len(series) or not stamps.size:
            for name in names:
                columns[name] = np.full(stamps.size, math.nan)
            continue
        index = latest_at(series, stamps)
        for name in names:
            values = series.values[name]
            columns[name] = np.where(index >= 0, values[np.clip(index, 0, None)], math.nan)
    return columns


def control_period(stamps: FloatArray) -> float:
    """Median spacing of the command stamps [s] (the contract's period when there are too few)."""
    if stamps.size < 2:
        return contract.CONTROL_PERIOD_S
    return float(np.median(np.diff(stamps)))
