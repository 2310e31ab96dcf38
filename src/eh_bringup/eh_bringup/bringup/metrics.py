"""The tracking metrics of a run from the controller's per-tick log (the definition of ``eh-sim``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from eh_bag.metrics import tracking_metrics
from eh_msgs_py import diagnostics as diag

METRICS_START = 2.0
"""Start of the metrics window [s] after the first tick (as eh-sim)."""


def log_metrics(log_path: Path, u_max: float, t_start: float = METRICS_START) -> dict[str, float]:
    """Tracking metrics of a controller log (time taken from its first tick)."""
    data = np.genfromtxt(log_path, delimiter=",", names=True)
    if data.size < 2:
        raise ValueError(f"{log_path}: fewer than two ticks logged")
    # Time from the first tick that ran the law (real time: the safe ticks before the data arrived
    # are not part of the run; lockstep: the first tick).
    engaged = np.flatnonzero(data["ok"] > 0)
    t = data["t"] - data["t"][engaged[0] if engaged.size else 0]
    period = float(np.median(np.diff(t)))
    valid = np.isfinite(data["x1"]) & np.isfinite(data["r"])
    return tracking_metrics(
        t[valid], data["r"][valid], data["x1"][valid], data["u"][valid], period, u_max=u_max, t_start=t_start
    )


def reported_u_max(statuses: dict[str, diag.StatusReport]) -> float:
    """The controller's command limit as it reports it on /diagnostics (inf when it has not)."""
    controller = statuses.get(diag.CONTROLLER_STATUS)
    value = controller.number("u_max") if controller else None
    return value if value is not None else math.inf


def format_metrics(metrics: dict[str, float]) -> str:
    """The metrics in one line, for the summary."""
    return (
        f"rms error {metrics['rms_error_m'] * 1e3:.3f} mm, max error {metrics['max_error_m'] * 1e3:.3f} mm, "
        f"u_peak {metrics['u_peak']:.3g}, saturated {metrics['saturated_fraction'] * 100:.1f} %, "
        f"control variation {metrics['control_variation']:.3g} 1/s (t >= {METRICS_START:g} s)"
    )
