"""The one time rule every reference generator follows."""

from __future__ import annotations

import math


def check_time(t: float, start_time: float) -> float:
    """``tau = t - start_time`` [s] for a valid sample time ``t`` [s].

    Raises ValueError for a non-finite ``t`` or one before the start time:
    a reference is defined only from the moment it was engaged.
    """
    if not math.isfinite(t):
        raise ValueError(f"reference sample time must be finite, got {t!r}")
    tau = t - start_time
    if tau < 0.0:
        raise ValueError(f"reference sample time {t!r} s is before the start time {start_time!r} s")
    return tau


__all__ = ["check_time"]
