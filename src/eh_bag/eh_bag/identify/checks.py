"""The input check: can this run be identified at all (long enough, the valve not saturated)?"""

from __future__ import annotations

import numpy as np

from eh_bag.identify.errors import NotIdentifiableError
from eh_bag.identify.types import RunArrays

MIN_DURATION_S = 2.0
"""Shortest run accepted [s] of complete samples (the load frequency needs a few periods)."""
MIN_UNSATURATED_FRACTION = 0.2
"""At least this share of the ticks must have the valve command off its extreme value."""


def check_arrays(data: RunArrays) -> None:
    """NotIdentifiableError (one line) when the run cannot be identified: too short, or the valve
    saturated."""
    n = data.t.size
    if n < 2:
        raise NotIdentifiableError(
            f"only {n} complete samples; identification needs at least {MIN_DURATION_S:g} s"
        )
    period = data.period
    complete = np.isfinite(data.x1) & np.isfinite(data.x2) & np.isfinite(data.x3) & np.isfinite(data.x4)
    complete &= np.isfinite(data.u)
    duration = float(np.count_nonzero(complete) * period) - period
    if duration < MIN_DURATION_S:
        raise NotIdentifiableError(
            f"too short: {duration:.3g} s of complete samples, identification needs at least "
            f"{MIN_DURATION_S:g} s"
        )
    u = data.u[complete]
    peak = float(np.max(np.abs(u)))
    if peak == 0.0:
        raise NotIdentifiableError("servovalve command is 0 throughout: nothing excites the plant")
    at_bound = np.abs(u) >= peak * (1.0 - 1e-9)
    if np.mean(~at_bound) < MIN_UNSATURATED_FRACTION:
        raise NotIdentifiableError(
            f"servovalve command saturated at |u| = {peak:.4g} in {np.mean(at_bound) * 100:.0f} % of the "
            f"ticks; identification needs at least {MIN_UNSATURATED_FRACTION * 100:.0f} % off the bound"
        )
