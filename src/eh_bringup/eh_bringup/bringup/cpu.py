"""The CPU time the run's processes used over the run (start-up excluded)."""

from __future__ import annotations

import math
import os
from pathlib import Path

from eh_bringup.processes import ProcessGroup
from eh_msgs_py import diagnostics as diag


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a live process (from /proc; NaN when unavailable)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8").rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_times(group: ProcessGroup) -> dict[str, float]:
    """The CPU time of each process of ``group`` now [s] (NaN for one that has exited)."""
    return {name: cpu_seconds(proc.pid) for name, proc in group.processes.items()}


def cpu_since(
    group: ProcessGroup,
    start: dict[str, float],
    statuses: dict[str, diag.StatusReport],
    timekeeper: str | None,
) -> dict[str, float]:
    """The CPU time of each process since ``start`` [s]. Lockstep: the timekeeper (the simulator) has
    exited, its /proc entry is gone; its last report on /diagnostics has its CPU."""
    cpu = {name: cpu_seconds(proc.pid) - start.get(name, math.nan) for name, proc in group.processes.items()}
    plant = statuses.get(diag.PLANT_STATUS)
    plant_cpu = plant.number(diag.KEY_PROCESS_CPU) if plant is not None else None
    if timekeeper in cpu and math.isnan(cpu[timekeeper]) and plant_cpu is not None:
        cpu[timekeeper] = plant_cpu - start.get(timekeeper, math.nan)
    return cpu
