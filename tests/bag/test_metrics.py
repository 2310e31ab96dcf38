"""Tracking metrics on synthetic signals whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eh_bag.metrics import tracking_metrics

PERIOD = 1e-3


def signals(duration: float = 4.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(round(duration / PERIOD)) * PERIOD
    r = 0.02 * np.sin(2 * np.pi * t)
    # error: 3 mm square wave after 2 s, a 50 mm transient before it (outside the window)
    error = np.where(t < 2.0, 0.05, np.where(np.arange(t.size) % 2 == 0, 0.003, -0.003))
    u = np.where(np.arange(t.size) % 4 < 2, 0.01, -0.004)
    return t, r, r + error, u


def test_known_values_over_the_window() -> None:
    t, r, x1, u = signals()
    metrics = tracking_metrics(t, r, x1, u, PERIOD, u_max=0.01)
    assert metrics["samples"] == 2000
    assert metrics["rms_error_m"] == pytest.approx(0.003, rel=1e-9)
    assert metrics["max_error_m"] == pytest.approx(0.003, rel=1e-9)
    assert metrics["u_peak"] == pytest.approx(0.01)
    assert metrics["saturated_fraction"] == pytest.approx(0.5)
    # u changes by 0.014 every second period: 999 changes over 1999 increments of 1 ms
    assert metrics["control_variation"] == pytest.approx(0.014 * 999 / (1999 * PERIOD), rel=1e-9)


def test_window_start_moves_the_error_in() -> None:
    t, r, x1, u = signals()
    metrics = tracking_metrics(t, r, x1, u, PERIOD, u_max=math.inf, t_start=0.0)
    assert metrics["max_error_m"] == pytest.approx(0.05)
    assert metrics["rms_error_m"] == pytest.approx(math.sqrt((0.05**2 + 0.003**2) / 2), rel=1e-9)
    assert metrics["saturated_fraction"] == 0.0


def test_constant_input_has_no_variation() -> None:
    t, r, x1, _ = signals()
    assert tracking_metrics(t, r, x1, np.full(t.size, 0.002), PERIOD, u_max=0.01)["control_variation"] == 0.0


def test_bad_arguments_are_rejected() -> None:
    t, r, x1, u = signals()
    with pytest.raises(ValueError, match="no samples at t >= t_start"):
        tracking_metrics(t, r, x1, u, PERIOD, u_max=0.01, t_start=10.0)
    with pytest.raises(ValueError, match="one length"):
        tracking_metrics(t, r[:-1], x1, u, PERIOD, u_max=0.01)
    with pytest.raises(ValueError, match="u_max must be positive"):
        tracking_metrics(t, r, x1, u, PERIOD, u_max=0.0)
    with pytest.raises(ValueError, match="control_period"):
        tracking_metrics(t, r, x1, u, 0.0, u_max=0.01)
