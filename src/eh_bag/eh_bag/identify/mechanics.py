"""The mechanics fit, eq. (2) in integral form by equation error: mass, spring, damping, the load's sine
and the friction of eq. (46)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from eh_bag.identify.errors import NotIdentifiableError
from eh_bag.identify.lsq import Fit, lagged_instruments, solve
from eh_bag.identify.signals import (
    STICK_MARGIN,
    central_difference,
    complete_rows,
    friction_velocity,
    simpson_integral,
    slip_mask,
)
from eh_bag.identify.types import FloatArray, RunArrays

LOAD_FREQUENCY_RANGE = (0.5, 200.0)
"""Search range of the load's angular frequency [rad/s]."""


def friction_basis(
    velocity: FloatArray, increment: FloatArray, stick_velocity: float, stribeck_velocity: float
) -> tuple[FloatArray, FloatArray]:
    """Fr = Fs b_s + Fc b_c of eq. (46): the two basis columns at the given Stribeck velocity.

    Outside the stick band Fr = sgn(x2) ((Fs - Fc) e + Fc), e = exp(-(|x2| - vb)/vs); inside,
    Fs sgn(increment of x2).
    """
    outside = np.abs(velocity) > stick_velocity
    decay = np.exp(-np.clip(np.abs(velocity) - stick_velocity, 0.0, None) / stribeck_velocity)
    sign = np.sign(velocity)
    b_static = np.where(outside, sign * decay, np.sign(increment))
    b_coulomb = np.where(outside, sign * (1.0 - decay), 0.0)
    return b_static, b_coulomb


def _load_frequency_guess(residual: FloatArray, keep: npt.NDArray[np.bool_], period: float) -> float:
    """Angular frequency [rad/s] of the strongest line of ``residual`` in :data:`LOAD_FREQUENCY_RANGE`.

    ``residual`` holds the kept periods; the left-out ones are zeros on the even grid (a gap of a
    few percent of the samples only lowers the line), zero-padded 8x for a fine grid.
    """
    even = np.zeros(keep.size)
    even[keep] = residual - residual.mean()
    padded = 8 * even.size
    spectrum = np.abs(np.fft.rfft(even * np.hanning(even.size), padded))
    omega = 2.0 * math.pi * np.fft.rfftfreq(padded, period)
    inside = (omega >= LOAD_FREQUENCY_RANGE[0]) & (omega <= LOAD_FREQUENCY_RANGE[1])
    return float(omega[inside][np.argmax(spectrum[inside])])


MECHANICS = (
    "m",
    "ks",
    "bd",
    "load_offset",
    "load_amplitude",
    "load_frequency",
    "load_phase",
    "static_friction",
    "coulomb_friction",
    "stribeck_velocity",
)


def fit_mechanics(
    data: RunArrays, area: float, stick_velocity: float, base: dict[str, float], two_stage: bool = True
) -> Fit:
    """Eq. (2) in integral form by equation error; parameters in the order of :data:`MECHANICS`.

    Over every two periods clear of the stick band (:func:`slip_mask`),
    m (x2[k+1] - x2[k-1]) = int (La x3 - ks x1 - bd x2 - M - Fr) dt by Simpson's rule, divided by
    2T so that the residual is a force [N]; two-stage least squares with lagged instruments.
    """
    period = data.period
    two = 2.0 * period
    velocity, noise = friction_velocity(data.x2)
    keep = slip_mask(velocity, stick_velocity + 2.0 * noise) & complete_rows(data)
    if np.count_nonzero(keep) < 20 * len(MECHANICS):
        raise NotIdentifiableError(
            f"the piston hardly moves: {np.count_nonzero(keep)} periods outside the stick band "
            f"|x2| <= {STICK_MARGIN * stick_velocity:g} m/s; identification needs motion"
        )

    def full(values: FloatArray) -> FloatArray:
        return simpson_integral(values, period) / two

    dv_full = central_difference(data.x2) / two
    force_full = full(area * data.x3)
    x1_full = full(data.x1)
    v_full = full(data.x2)
    sign = np.sign(velocity)

    def friction_full(vs: float) -> tuple[FloatArray, FloatArray]:
        b_s, b_c = friction_basis(velocity, sign, stick_velocity, vs)
        return full(b_s), full(b_c)

    def load_full(omega: float, phase: float) -> FloatArray:
        return full(np.sin(omega * data.t + phase))

    bs_full, bc_full = friction_full(base["stribeck_velocity"])
    regressors = np.column_stack([dv_full, x1_full, v_full, np.ones_like(dv_full), bs_full, bc_full])
    columns = regressors[keep]
    force = force_full[keep]
    theta, *_ = np.linalg.lstsq(columns, force, rcond=None)
    omega0 = _load_frequency_guess(force - columns @ theta, keep, period)
    sin0, cos0 = load_full(omega0, 0.0), load_full(omega0, 0.5 * math.pi)
    instruments = np.column_stack([lagged_instruments(regressors), sin0, cos0])[keep]
    linear = np.column_stack([columns, sin0[keep], cos0[keep]])
    projected = instruments @ np.linalg.lstsq(instruments, linear, rcond=None)[0]
    theta, *_ = np.linalg.lstsq(projected, force, rcond=None)
    m, ks, bd, offset, fs, fc, s_coef, c_coef = theta.tolist()

    dv, i_x1, i_v = dv_full[keep], x1_full[keep], v_full[keep]

    def residual(p: FloatArray) -> FloatArray:
        m_, ks_, bd_, m0, amp, om, ph, fs_, fc_, vs_ = p
        bs, bc = friction_full(vs_)
        model = m_ * dv + ks_ * i_x1 + bd_ * i_v + m0 + amp * load_full(om, ph)[keep]
        return np.asarray(model + fs_ * bs[keep] + fc_ * bc[keep] - force, dtype=float)

    start = np.array(
        [
            max(m, 1e-3),
            max(ks, 1e-3),
            max(bd, 1e-3),
            offset,
            max(math.hypot(s_coef, c_coef), 1e-3),
            omega0,
            math.atan2(c_coef, s_coef),
            max(fs, 1e-3),
            max(fc, 1e-3),
            base["stribeck_velocity"],
        ]
    )
    inf = np.inf
    bounds = (
        [0.0, 0.0, 0.0, -inf, 0.0, LOAD_FREQUENCY_RANGE[0], -2 * math.pi, 0.0, 0.0, 1e-4],
        [inf, inf, inf, inf, inf, LOAD_FREQUENCY_RANGE[1], 2 * math.pi, inf, inf, 1.0],
    )
    return solve(residual, start, bounds, instruments if two_stage else None)
