"""Sampled-signal helpers of the equation-error fits: two-period integrals and differences, the stick-band
and gap masks, the sensor noise level, the velocity the friction sees and the velocity derived from x1."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.signal import savgol_filter

from eh_bag.identify.lsq import INSTRUMENT_LAG
from eh_bag.identify.types import FloatArray, RunArrays


def noise_level(values: FloatArray) -> float:
    """Sensor noise std estimated from the second difference (var 6 s^2 for white noise)."""
    return float(np.nanstd(np.diff(values, 2)) / math.sqrt(6.0))


def simpson_integral(values: FloatArray, period: float) -> FloatArray:
    """Integral of a sampled signal over [t_k-1, t_k+1] by Simpson's rule, for k = 1 .. n-2.

    Error (wT)^4/180 of the integrand's content at w: 2e-4 at the hydraulic mode (453 rad/s) at
    1 kHz, against 1.7 % for the trapezoid rule and about 2 % for a 15-sample Savitzky-Golay
    derivative (measured: alpha and gamma came out 2.3 % low with it).
    """
    return (period / 3.0) * (values[:-2] + 4.0 * values[1:-1] + values[2:])


def central_difference(values: FloatArray) -> FloatArray:
    """x[k+1] - x[k-1] for k = 1 .. n-2 (the exact integral of x' over the same two periods)."""
    return values[2:] - values[:-2]


STICK_MARGIN = 1.2
"""Periods whose samples come within this factor of the stick band are left out of the mechanics fit."""


def slip_mask(velocity: FloatArray, stick_velocity: float) -> npt.NDArray[np.bool_]:
    """For k = 1 .. n-2, True where x2 stays clear of the stick band over [t_k-1, t_k+1].

    Inside the band the stick branch of eq. (46) switches its sign with the velocity increment
    every friction sample (0.1 ms in the simulator): a sliding mode that holds x2' near 0, so the
    friction there is the force that balances the others (at most Fs), not a function of the
    samples. Those periods (3.5 % of a Chen run) carry no equation for the parameters; Fs is
    identified from the slip branch, (Fs - Fc) exp(-(|x2| - vb)/vs) + Fc, whose value at the
    band edge it is. Measured: with the band in the fit the true parameters leave a 51 N RMS
    residual (sign errors of about 370 N in the band), without it 0.1 N.
    """
    clear = np.abs(velocity) > STICK_MARGIN * stick_velocity
    same_side = np.sign(velocity[:-2]) == np.sign(velocity[2:])
    return np.asarray(clear[:-2] & clear[1:-1] & clear[2:] & same_side, dtype=bool)


def complete_rows(data: RunArrays) -> npt.NDArray[np.bool_]:
    """For k = 1 .. n-2, True where samples k - INSTRUMENT_LAG - 2 .. k + 1 are all present.

    A bag can miss ticks (NaN rows on the even grid): the two-period integrals need k-1..k+1 and
    their instruments (the rows :data:`INSTRUMENT_LAG` and one more before) the samples down to
    k - INSTRUMENT_LAG - 2.
    """
    present = np.isfinite(data.x1) & np.isfinite(data.x2) & np.isfinite(data.x3) & np.isfinite(data.x4)
    present &= np.isfinite(data.u)
    span = INSTRUMENT_LAG + 4
    # Windows of ``span`` samples ending at k + 1, for k = 1 .. n-2.
    counts = np.convolve(present.astype(float), np.ones(span), mode="full")[: present.size]
    window = counts >= span - 0.5
    out = np.zeros(present.size - 2, dtype=bool)
    out[:] = window[2:]
    return out


VELOCITY_NOISE_SMOOTHING = 1e-3
"""Estimated x2 noise [m/s] above which the friction basis and the stick-band mask use a
Savitzky-Golay-smoothed velocity (15 samples, quadratic): the friction is a nonlinear function of
x2, and noise in its argument biases its mean (exp(s^2 / 2 vs^2): 8 % at 5 mm/s)."""


SMOOTHING_NOISE_GAIN = 0.389
"""Noise std gain of that filter, sqrt(sum h^2) of its 15 coefficients."""


def friction_velocity(velocity: FloatArray) -> tuple[FloatArray, float]:
    """(velocity for the friction basis and the mask, the noise std left in it [m/s])."""
    noise = noise_level(velocity)
    if noise <= VELOCITY_NOISE_SMOOTHING:
        return velocity, noise
    # Gaps (NaN) stay gaps: the filter runs on the interpolated signal, its output there is dropped.
    smoothed = np.asarray(savgol_filter(_filled(velocity), 15, 2), dtype=float)
    return np.where(np.isfinite(velocity), smoothed, math.nan), SMOOTHING_NOISE_GAIN * noise


def _filled(values: FloatArray) -> FloatArray:
    """``values`` with NaN gaps linearly interpolated (for filters; the gaps are masked afterwards)."""
    finite = np.isfinite(values)
    if finite.all() or not finite.any():
        return values
    index = np.arange(values.size)
    return np.interp(index, index[finite], values[finite])


VELOCITY_WINDOW = 7
"""Savitzky-Golay window [samples] (cubic) of the velocity derived from x1 when x2 is not recorded."""


def velocity_from_position(position: FloatArray, period: float) -> FloatArray:
    """x2 [m/s] from the sampled x1 [m]: the derivative of a local cubic fit over 7 samples."""
    finite = np.isfinite(position)
    out = np.full(position.size, math.nan)
    if np.count_nonzero(finite) > VELOCITY_WINDOW:
        filled = np.interp(np.arange(position.size), np.flatnonzero(finite), position[finite])
        out = np.asarray(savgol_filter(filled, VELOCITY_WINDOW, 3, deriv=1, delta=period), dtype=float)
        out[~finite] = math.nan
    return out
