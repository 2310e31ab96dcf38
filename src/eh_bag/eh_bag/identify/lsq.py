"""Least squares with intervals: the (two-stage) fit, its covariance from the Jacobian with the residual's
correlation time, which estimates ended on a bound, and the lagged instruments of the two-stage fits."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from eh_bag.identify.types import FloatArray

CI_SIGMAS = 1.96
"""Half-width of the reported intervals in standard deviations (95 %)."""
BOUND_TOLERANCE = 1e-6
"""An estimate within this share of its start value's scale of a bound of its fit ended on the bound."""


def _correlation_time(residual: FloatArray) -> float:
    """Integrated autocorrelation time of a residual [samples] (>= 1), summed to the first zero."""
    r = residual - residual.mean()
    n = r.size
    spectrum = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    if acf[0] <= 0.0:
        return 1.0
    acf = acf / acf[0]
    negative = np.flatnonzero(acf <= 0.0)
    stop = int(negative[0]) if negative.size else n
    return max(1.0, float(2.0 * np.sum(acf[:stop]) - 1.0))


@dataclass(frozen=True)
class Fit:
    x: FloatArray
    ci: FloatArray
    correlation: FloatArray
    residual: FloatArray
    rms: float
    at_bound: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))


def solve(
    residual: Callable[[FloatArray], FloatArray],
    start: FloatArray,
    bounds: tuple[Sequence[float], Sequence[float]],
    instruments: FloatArray | None = None,
) -> Fit:
    """least_squares from ``start``; intervals from the Jacobian with the correlation-time correction.

    With ``instruments`` Z (one row per residual) the projected residual P_Z r is minimised: the
    (nonlinear) two-stage least squares, consistent when the regressors carry sensor noise that Z
    does not (lagged samples: the noise of the sensors is independent from period to period), where
    plain least squares is biased towards zero along the weakly excited directions. The
    covariance is then s^2 (J^T P_Z J)^-1 with s^2 from the unprojected residual.
    """
    scale = np.where(np.abs(start) > 0.0, np.abs(start), 1.0)
    basis = None if instruments is None else np.linalg.qr(instruments, mode="reduced")[0]

    def scaled(z: FloatArray) -> FloatArray:
        r = residual(z * scale)
        return r if basis is None else np.asarray(basis.T @ r, dtype=float)

    lower = np.asarray(bounds[0], dtype=float) / scale
    upper = np.asarray(bounds[1], dtype=float) / scale
    z0 = np.clip(start / scale, lower + 1e-12, upper - 1e-12)
    result = least_squares(scaled, z0, bounds=(lower, upper), method="trf", x_scale="jac", max_nfev=200)
    x = result.x * scale
    res = np.asarray(residual(x), dtype=float)
    jac = _jacobian(residual, x, scale)
    if basis is not None:
        jac = basis.T @ jac
    dof = max(res.size - x.size, 1)
    variance = float(res @ res) / dof * _correlation_time(res)
    # In the scaled parameters (each ~1) J^T J is well conditioned; in SI units it spans 1e20 and a
    # pseudo-inverse drops the weakly determined directions (intervals 1000x too narrow, measured).
    jac_scaled = jac * scale
    cov = np.linalg.pinv(jac_scaled.T @ jac_scaled, rcond=1e-12) * variance * np.outer(scale, scale)
    sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = cov / np.outer(sigma, sigma)

    # On a bound: within BOUND_TOLERANCE of it in the scaled parameters (each ~1 at the start).
    def near(distance: FloatArray, bound: FloatArray) -> npt.NDArray[np.bool_]:
        finite = np.isfinite(bound)
        margin = BOUND_TOLERANCE * np.maximum(1.0, np.abs(np.where(finite, bound, 0.0)))
        return np.asarray(finite & (distance <= margin), dtype=bool)

    at_bound = near(result.x - lower, lower) | near(upper - result.x, upper)
    return Fit(x, CI_SIGMAS * sigma, correlation, res, float(np.sqrt(np.mean(res**2))), at_bound)


def _jacobian(residual: Callable[[FloatArray], FloatArray], x: FloatArray, scale: FloatArray) -> FloatArray:
    """d residual / d x at ``x`` by central differences (steps 1e-6 of each parameter's scale)."""
    columns = []
    for i in range(x.size):
        step = np.zeros(x.size)
        step[i] = 1e-6 * scale[i]
        columns.append((residual(x + step) - residual(x - step)) / (2.0 * step[i]))
    return np.column_stack(columns)


INSTRUMENT_LAG = 3
"""Lag [samples] of the instruments: the two-period integrals use samples k-1..k+1, so samples
k-4..k-2 share no sensor noise with them. Only past samples: in closed loop the command, and so
the later spool and pressure, answer the noise of the samples before them."""


def lagged_instruments(columns: FloatArray, lag: int = INSTRUMENT_LAG) -> FloatArray:
    """The columns delayed by ``lag`` and ``lag + 1`` samples (the first rows repeated)."""
    out = []
    for shift in (lag, lag + 1):
        out.append(
            np.concatenate([np.repeat(columns[:1], shift, axis=0), columns[: columns.shape[0] - shift]])
        )
    return np.column_stack(out)
