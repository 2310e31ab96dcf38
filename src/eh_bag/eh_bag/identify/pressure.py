"""The pressure fit, eq. (5) in integral form by equation error: alpha, beta, gamma."""

from __future__ import annotations

import numpy as np

from eh_bag.identify.lsq import Fit, lagged_instruments, solve
from eh_bag.identify.signals import (
    central_difference,
    complete_rows,
    friction_velocity,
    simpson_integral,
    slip_mask,
)
from eh_bag.identify.types import FloatArray, RunArrays

PRESSURE = ("alpha", "beta", "gamma")


def pressure_regressor(x3: FloatArray, x4: FloatArray, supply: float) -> FloatArray:
    """sqrt(max(Ps - sgn(x4) x3, 0)) x4 of eq. (5) [sqrt(Pa) m]."""
    return np.sqrt(np.clip(supply - np.sign(x4) * x3, 0.0, None)) * x4


def fit_pressure(
    data: RunArrays, supply: float, stick_velocity: float, base: dict[str, float], two_stage: bool = True
) -> Fit:
    """Eq. (5) in integral form by equation error (Simpson over two periods); alpha, beta, gamma.

    Two-stage least squares with lagged instruments: alpha x2 and gamma sqrt(.) x4 nearly cancel
    (the flow sets the velocity), x3' is their small difference, so sensor noise in x2 and x4 biased
    the plain least squares by -13 % with the 'rig' sensors (bench identify, 20 s Chen run), the
    two-stage fit by -0.6 %.
    The periods in the stick band are left out here too: the friction's 0.1 ms switching there
    puts content into x2 and x3 that 1 kHz samples cannot integrate (measured with the true
    parameters: residual 1.5e6 Pa/s RMS with them, 1.3e5 Pa/s without).
    """
    period = data.period
    two = 2.0 * period
    velocity, noise = friction_velocity(data.x2)
    keep = slip_mask(velocity, stick_velocity + 2.0 * noise) & complete_rows(data)
    dx3 = central_difference(data.x3)[keep] / two
    regressors = np.column_stack(
        [
            -simpson_integral(data.x2, period) / two,
            -simpson_integral(data.x3, period) / two,
            simpson_integral(pressure_regressor(data.x3, data.x4, supply), period) / two,
        ]
    )
    instruments = lagged_instruments(regressors)[keep]
    columns = regressors[keep]
    projected = instruments @ np.linalg.lstsq(instruments, columns, rcond=None)[0]
    theta, *_ = np.linalg.lstsq(projected, dx3, rcond=None)
    start = np.array(
        [
            theta[0] if theta[0] > 0 else base["alpha"],
            theta[1] if theta[1] > 0 else max(base["beta"], 1e-3),
            theta[2] if theta[2] > 0 else base["gamma"],
        ]
    )

    def residual(p: FloatArray) -> FloatArray:
        return np.asarray(columns @ p - dx3, dtype=float)

    bounds = ([0.0, 0.0, 0.0], [np.inf, np.inf, np.inf])
    return solve(residual, start, bounds, instruments if two_stage else None)
