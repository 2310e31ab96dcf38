"""Tracking metrics of a run: one definition for ``eh-sim --json`` and ``eh-bag report``.

All metrics are taken over the evaluation window t >= ``t_start`` (2 s by
default, after the engagement transient), on samples one control period
apart:

- ``rms_error_m``: sqrt(mean(e^2)) with e = x1 - r [m];
- ``max_error_m``: max |e| [m];
- ``u_peak``: max |u| [-];
- ``saturated_fraction``: fraction of samples with |u| >= u_max [-]
  (0 for an unbounded input, u_max = inf);
- ``control_variation``: sum |u[k] - u[k-1]| / duration [1/s], the mean
  absolute command increment per second, a measure of chattering; the
  duration is the number of increments times the control period;
- ``samples``: number of samples in the window, ``t_start`` [s].
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

SATURATION_TOLERANCE = 1e-9
"""Relative tolerance of the saturation test |u| >= u_max (1 - tol): a clipped command counts."""


def tracking_metrics(
    t: npt.ArrayLike,
    r: npt.ArrayLike,
    x1: npt.ArrayLike,
    u: npt.ArrayLike,
    control_period: float,
    *,
    u_max: float,
    t_start: float = 2.0,
) -> dict[str, float]:
    """Metrics of the tracking error x1 - r and of the input u over t >= ``t_start``.

    ``t`` [s], ``r`` and ``x1`` [m], ``u`` [-] are equal-length sequences,
    one sample per ``control_period`` [s]; ``u_max`` > 0 is the input bound
    (``math.inf`` for none). Raises ValueError for mismatched lengths, a
    non-positive period or bound, or an empty window.
    """
    time = np.asarray(t, dtype=float)
    reference = np.asarray(r, dtype=float)
    position = np.asarray(x1, dtype=float)
    command = np.asarray(u, dtype=float)
    if not (time.shape == reference.shape == position.shape == command.shape) or time.ndim != 1:
        raise ValueError(
            "t, r, x1 and u must be 1-D sequences of one length, got shapes "
            f"{time.shape}, {reference.shape}, {position.shape}, {command.shape}"
        )
    if not (math.isfinite(control_period) and control_period > 0.0):
        raise ValueError(f"control_period must be positive and finite, got {control_period!r}")
    if not u_max > 0.0:
        raise ValueError(f"u_max must be positive (math.inf for an unbounded input), got {u_max!r}")
    window = time >= t_start
    count = int(np.count_nonzero(window))
    if count == 0:
        raise ValueError(
            f"no samples at t >= t_start = {t_start:g} s (run ends at {time.max(initial=-math.inf):g} s)"
        )
    error = position[window] - reference[window]
    command = command[window]
    increments = np.abs(np.diff(command))
    variation = float(increments.sum() / (increments.size * control_period)) if increments.size else 0.0
    return {
        "rms_error_m": float(np.sqrt(np.mean(error**2))),
        "max_error_m": float(np.max(np.abs(error))),
        "u_peak": float(np.max(np.abs(command))),
        "saturated_fraction": float(np.mean(np.abs(command) >= u_max * (1.0 - SATURATION_TOLERANCE))),
        "control_variation": variation,
        "samples": float(count),
        "t_start": float(t_start),
    }


__all__ = ["SATURATION_TOLERANCE", "tracking_metrics"]
