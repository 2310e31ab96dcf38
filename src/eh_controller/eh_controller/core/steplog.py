"""The controller's per-step CSV log (``log_path``): rows kept as flat doubles, written at exit."""

from __future__ import annotations

import csv
import math
from array import array
from pathlib import Path

from eh_msgs_py.samples import Measurement, ReferenceSample

LOG_COLUMNS = ("t", "stamp", "r", "x1", "x2", "x3", "x4", "u", "ok")
"""Per tick: tick time t [s] (steady clock in real time, sim time in lockstep) and the joint_states stamp
[s] (ROS time), r (at the stamp in real time), the measurement x1..x4 (SI, the state of the paper's
model (8)), the command u [-] and whether the law produced it (1/0)."""


class StepLog:
    """The rows, LOG_COLUMNS doubles per step: an ``array`` is not GC-tracked, so a long run's log does
    not make the collector's full passes (which scan every tuple of a list of rows) ever longer."""

    def __init__(self) -> None:
        self.data = array("d")

    def __len__(self) -> int:
        return len(self.data) // len(LOG_COLUMNS)

    def row(
        self,
        now: float,
        u: float,
        ok: bool,
        measurement: Measurement | None,
        reference: ReferenceSample | None,
        stamp: float,
    ) -> None:
        """One step's row; ``stamp``: the latched joint_states stamp (NaN: none)."""
        r = reference.r if reference is not None else math.nan
        if measurement is None:
            self.data.extend((now, math.nan, r, math.nan, math.nan, math.nan, math.nan, u, float(ok)))
            return
        m = measurement
        self.data.extend(
            (
                now,
                stamp,
                r,
                m.piston_position,
                m.piston_velocity,
                m.load_pressure,
                m.spool_position,
                u,
                float(ok),
            )
        )

    def write(self, path: str | Path) -> None:
        """The CSV: a header of LOG_COLUMNS, the floats as ``repr`` (exact), ``ok`` as 0/1."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        with target.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(LOG_COLUMNS)
            width = len(LOG_COLUMNS)
            for start in range(0, len(self.data), width):
                row = self.data[start : start + width]
                writer.writerow([repr(v) for v in row[:-1]] + [int(row[-1])])
