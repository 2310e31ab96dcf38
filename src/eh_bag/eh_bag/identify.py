"""``eh-bag identify``: estimate the paper's plant parameters from a recorded run.

The model is the Sec. II / IV plant (Loukianov et al. 2009; ``shared/paper/NOTES.md``):

    x1' = x2                                                     (1)
    m x2' = -ks x1 - bd x2 + La x3 - M(t) - Fr(x2)               (2), (8)
    x3' = -alpha x2 - beta x3 + gamma sqrt(Ps - sgn(x4) x3) x4   (5), (8)
    x4' = -(1/tau) x4 + (Ka/tau) u                               (7), design model (8)
    x4'' = -an x4 - bn x4' + cn u                                (6), simulation plant
    M(t) = M0 + A sin(omega t + phi),  Fr of eq. (46)

It is fitted in three independent parts, each with
:func:`scipy.optimize.least_squares`:

- mechanics, eq. (2): equation error in integral form. Over two periods,
  m (x2[k+1] - x2[k-1]) = int (La x3 - ks x1 - bd x2 - M - Fr) dt, the
  integral by Simpson's rule (no derivative of a measured signal is
  formed). Unknowns m, ks, bd, the load M0, A, omega, phi, and the friction
  levels Fs, Fc and Stribeck velocity vs; start values from a linear fit at
  the base vs, with omega at the peak of the residual's spectrum. The
  periods in the stick band are left out (:func:`slip_mask`). The
  stick-band half-width and the piston area La come from the base file (La
  is geometry, and only ratios to La are identifiable: the equation is
  homogeneous in (m, ks, bd, La, M, Fr)).
- pressure, eq. (5): the same integral form, linear in alpha, beta, gamma;
  the supply pressure Ps comes from the base file (it is set on the pump).
- servovalve, eqs. (6)-(7): simulation (output) error on the spool
  position. The ZOH discretisation of a linear valve is exact, so the
  model's x4 is ``scipy.signal.lfilter`` of the recorded u; start values
  from the linear ARX fit, whose poles give an, bn, cn.

Both equation-error fits are two-stage least squares with instruments
lagged by :data:`INSTRUMENT_LAG` samples (:func:`_solve`): with sensor
noise, plain least squares is biased (measured on a 20 s Chen run with the
'rig' sensors, ``python -m eh_bringup.bench identify``: m -38 %, alpha and
gamma -13 %; two-stage: -0.5 %). Choices and
their measured effect: docs/identification.md. A simulation-error fit of
the mechanics and pressure would integrate the plant 20 000 periods per
Jacobian column and, open-loop, drifts (the valve integrates into
position), so it is used for the valve only.

Confidence intervals are 95 % (1.96 sigma) from the Jacobian at the
solution, cov = s^2 (J^T J)^-1 (J^T P_Z J for 2SLS), with the residual
variance inflated by the residual's correlation time (residuals of
overlapping two-period integrals at 1 kHz are not independent). A
parameter whose interval is wider than :data:`EXCITED_RELATIVE_CI` of its
value is reported as not excited (or buried in noise) by the run and keeps
its base value in the written plant file; m, ks, bd are also reported
when two of them correlate above :data:`SEPARATION_CORRELATION`.

An estimate that ends on a bound of its fit, or whose fit describes its data poorly (nrmse above
:data:`POOR_FIT_NRMSE_OUTPUT_ERROR` for the valve fits, :data:`POOR_FIT_NRMSE_EQUATION_ERROR` for the
others), is named and not written either; the design model's Ka and tau then come from the
second-order valve fit (cn/an, bn/an) when that one is trusted (:func:`_flag_fit_quality`, issue 31).
``eh-bag identify`` then checks the design for the identified plant before recommending it
(:mod:`eh_bag.design_check`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from scipy.optimize import least_squares
from scipy.signal import lfilter, lfiltic

from eh_bag.storage import BagError

FloatArray = npt.NDArray[np.float64]

MIN_DURATION_S = 2.0
"""Shortest run accepted [s] of complete samples (the load frequency needs a few periods)."""
MIN_UNSATURATED_FRACTION = 0.2
"""At least this share of the ticks must have the valve command off its extreme value."""
LOAD_FLOOR = 1e-3
"""A load sine below this share of the RMS of La x3 (or below 3x its interval) is not seen: without
noise the intervals only measure the model's discretisation error, and a spurious line of a few
tenths of a newton comes out 'significant' (measured 0.26 N +- 2e-6 N with no load sine at all)."""
HUMP_SEEN = 0.05
"""Static friction and Stribeck velocity are 'not resolved' when the hump (Fs - Fc) exp(-(|x2| - vb)
/ vs) has decayed below this share where the kept (slip) data begin."""
EXCITED_RELATIVE_CI = 0.5
"""A parameter whose 95 % interval half-width exceeds this share of its value is 'not excited'."""
SEPARATION_CORRELATION = 0.995
"""|correlation| of two estimates above which the run cannot separate them."""
CI_SIGMAS = 1.96
"""Half-width of the reported intervals in standard deviations (95 %)."""
LOAD_FREQUENCY_RANGE = (0.5, 200.0)
"""Search range of the load's angular frequency [rad/s]."""
POOR_FIT_NRMSE_OUTPUT_ERROR = 0.4
"""A valve fit (output error on x4) whose residual RMS exceeds this share of the spool's RMS fits its
data poorly. Measured (10 s offline runs, Chen and excitation, ideal and 'rig' sensors, the paper's,
the changed, a heavier, a lighter and a slow-valve rig; docs/identification.md): first order 0.012-0.2
where it describes the valve, 0.75-0.82 on the heavier rig (a chattering command the first-order model
passes and the valve's second order filters); second order at most 0.04."""
POOR_FIT_NRMSE_EQUATION_ERROR = 0.9
"""The same for the equation-error fits (mechanics, pressure), whose residual holds the differentiated
sensor noise: measured at most 0.09 (mechanics) and 0.54 (pressure, 'rig' sensors) on the same runs;
above 0.9 the model explains less than a fifth of the target's variance."""
BOUND_TOLERANCE = 1e-6
"""An estimate within this share of its start value's scale of a bound of its fit ended on the bound."""


@dataclass(frozen=True)
class RunArrays:
    """A run on an even grid of the controller's ticks: samples at t_k, the command u_k held to t_k+1.

    A missing tick is a NaN row (the fits leave out what touches it). The spool velocity is not
    used: the valve fits need only x4.
    """

    t: FloatArray
    x1: FloatArray
    x2: FloatArray
    x3: FloatArray
    x4: FloatArray
    u: FloatArray
    velocity_derived: bool = False
    """x2 was not recorded and is the derivative of x1 (:func:`velocity_from_position`)."""

    @property
    def period(self) -> float:
        """Median sample spacing [s] (the grid is even; missing ticks are NaN rows)."""
        return float(np.median(np.diff(self.t)))


@dataclass(frozen=True)
class Estimate:
    """One identified parameter: value, 95 % half-width (NaN: no interval), base value, unit."""

    name: str
    value: float
    ci: float
    base: float
    unit: str
    excited: bool = True
    note: str = ""
    on_bound: bool = False
    """The fit ended on a bound of this parameter: the data asked for a value the model does not allow."""
    poor_fit: bool = False
    """The fit this parameter belongs to describes its data poorly (:data:`POOR_FIT_NRMSE_OUTPUT_ERROR`)."""
    derived: float | None = None
    """The value handed to the plant file instead of the estimate, from another fit (Ka, tau from the
    second-order valve when either first-order one is not trusted: both from one model)."""
    derived_from: str = ""

    @property
    def relative_ci(self) -> float:
        """Half-width over |value| (inf for a zero value)."""
        return self.ci / abs(self.value) if self.value != 0.0 else math.inf

    @property
    def trusted(self) -> bool:
        """Excited, inside its bounds and from a fit that describes its data."""
        return self.excited and not self.on_bound and not self.poor_fit

    @property
    def written(self) -> float:
        """The value the plant file (and a design from it) gets: derived, estimate, or base value."""
        if self.derived is not None:
            return self.derived
        return self.value if self.trusted else self.base

    @property
    def source(self) -> str:
        """Where :attr:`written` comes from: 'estimate', 'base' or the fit it was derived from."""
        if self.derived is not None:
            return self.derived_from
        return "estimate" if self.trusted else "base"

    @property
    def flags(self) -> list[str]:
        """Why the estimate is not trusted ('not excited', 'on a bound', 'poor fit'); empty if it is."""
        out = [] if self.excited else ["not excited"]
        if self.on_bound:
            out.append("on a bound")
        if self.poor_fit:
            out.append("poor fit")
        return out


@dataclass
class Identification:
    """What ``identify`` found: the estimates by name, the warnings, and fit statistics."""

    estimates: dict[str, Estimate]
    warnings: list[str] = field(default_factory=list)
    fit: dict[str, float] = field(default_factory=dict)
    curves: dict[str, FloatArray] = field(default_factory=dict)
    duration_s: float = 0.0
    fit_quality: dict[str, str] = field(default_factory=dict)
    """Per fit ('mechanics', 'pressure', 'valve_first_order', 'valve_second_order'): 'good' or 'poor'."""
    design_check: Any = None
    """What :func:`eh_bag.design_check.check_design` predicted for the design from this plant (or None)."""

    def value(self, name: str) -> float:
        """The value to use for ``name``: the estimate when trusted (excited, not on a bound, from a fit
        that describes its data), else what another fit gives for it, else the base value."""
        return self.estimates[name].written


# Plant-file fields of each identified parameter (section, key) in eh_plant_sim/config/plant.yaml.
PLANT_FIELDS: dict[str, tuple[str, str]] = {
    "m": ("plant", "mass"),
    "ks": ("plant", "spring_stiffness"),
    "bd": ("plant", "viscous_damping"),
    "alpha": ("plant", "alpha"),
    "beta": ("plant", "beta"),
    "gamma": ("plant", "gamma"),
    "Ka": ("plant", "valve_gain"),
    "tau": ("plant", "valve_time_constant"),
    "an": ("plant", "valve_an"),
    "bn": ("plant", "valve_bn"),
    "cn": ("plant", "valve_cn"),
    "load_offset": ("disturbance", "load_offset"),
    "load_amplitude": ("disturbance", "load_amplitude"),
    "load_frequency": ("disturbance", "load_frequency"),
    "static_friction": ("disturbance", "static_friction"),
    "coulomb_friction": ("disturbance", "coulomb_friction"),
    "stribeck_velocity": ("disturbance", "stribeck_velocity"),
}
UNITS = {
    "m": "kg",
    "ks": "N/m",
    "bd": "N s/m",
    "alpha": "N/m^3",
    "beta": "1/s",
    "gamma": "sqrt(kg)/(m s^2 sqrt(m))",
    "Ka": "-",
    "tau": "s",
    "an": "1/s^2",
    "bn": "1/s",
    "cn": "1/s^2",
    "load_offset": "N",
    "load_amplitude": "N",
    "load_frequency": "rad/s",
    "load_phase": "rad",
    "static_friction": "N",
    "coulomb_friction": "N",
    "stribeck_velocity": "m/s",
}


def base_values(base: dict[str, Any]) -> dict[str, float]:
    """The base plant file's value of every identified parameter, scale factors applied."""
    disturbance = base["disturbance"]
    out = {name: float(base[section][key]) for name, (section, key) in PLANT_FIELDS.items()}
    out["load_amplitude"] *= float(disturbance["load_scale"])
    out["static_friction"] *= float(disturbance["friction_scale"])
    out["coulomb_friction"] *= float(disturbance["friction_scale"])
    out["load_phase"] = 0.0
    return out


# --- input checks -----------------------------------------------------------------------------------


def check_arrays(data: RunArrays) -> None:
    """BagError (one line) when the run cannot be identified: too short, or the valve saturated."""
    n = data.t.size
    if n < 2:
        raise BagError(f"only {n} complete samples; identification needs at least {MIN_DURATION_S:g} s")
    period = data.period
    complete = np.isfinite(data.x1) & np.isfinite(data.x2) & np.isfinite(data.x3) & np.isfinite(data.x4)
    complete &= np.isfinite(data.u)
    duration = float(np.count_nonzero(complete) * period) - period
    if duration < MIN_DURATION_S:
        raise BagError(
            f"too short: {duration:.3g} s of complete samples, identification needs at least "
            f"{MIN_DURATION_S:g} s"
        )
    u = data.u[complete]
    peak = float(np.max(np.abs(u)))
    if peak == 0.0:
        raise BagError("servovalve command is 0 throughout: nothing excites the plant")
    at_bound = np.abs(u) >= peak * (1.0 - 1e-9)
    if np.mean(~at_bound) < MIN_UNSATURATED_FRACTION:
        raise BagError(
            f"servovalve command saturated at |u| = {peak:.4g} in {np.mean(at_bound) * 100:.0f} % of the "
            f"ticks; identification needs at least {MIN_UNSATURATED_FRACTION * 100:.0f} % off the bound"
        )


# --- least squares with intervals ---------------------------------------------------------------------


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
class _Fit:
    x: FloatArray
    ci: FloatArray
    correlation: FloatArray
    residual: FloatArray
    rms: float
    at_bound: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))


def _solve(
    residual: Callable[[FloatArray], FloatArray],
    start: FloatArray,
    bounds: tuple[Sequence[float], Sequence[float]],
    instruments: FloatArray | None = None,
) -> _Fit:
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
    return _Fit(x, CI_SIGMAS * sigma, correlation, res, float(np.sqrt(np.mean(res**2))), at_bound)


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


def noise_level(values: FloatArray) -> float:
    """Sensor noise std estimated from the second difference (var 6 s^2 for white noise)."""
    return float(np.nanstd(np.diff(values, 2)) / math.sqrt(6.0))


# --- the three parts ----------------------------------------------------------------------------------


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


VELOCITY_NOISE_SMOOTHING = 1e-3
"""Estimated x2 noise [m/s] above which the friction basis and the stick-band mask use a
Savitzky-Golay-smoothed velocity (15 samples, quadratic): the friction is a nonlinear function of
x2, and noise in its argument biases its mean (exp(s^2 / 2 vs^2): 8 % at 5 mm/s)."""


SMOOTHING_NOISE_GAIN = 0.389
"""Noise std gain of that filter, sqrt(sum h^2) of its 15 coefficients."""


def friction_velocity(velocity: FloatArray) -> tuple[FloatArray, float]:
    """(velocity for the friction basis and the mask, the noise std left in it [m/s])."""
    from scipy.signal import savgol_filter  # noqa: PLC0415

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


def fit_mechanics(
    data: RunArrays, area: float, stick_velocity: float, base: dict[str, float], two_stage: bool = True
) -> _Fit:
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
        raise BagError(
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
    return _solve(residual, start, bounds, instruments if two_stage else None)


PRESSURE = ("alpha", "beta", "gamma")


def pressure_regressor(x3: FloatArray, x4: FloatArray, supply: float) -> FloatArray:
    """sqrt(max(Ps - sgn(x4) x3, 0)) x4 of eq. (5) [sqrt(Pa) m]."""
    return np.sqrt(np.clip(supply - np.sign(x4) * x3, 0.0, None)) * x4


def fit_pressure(
    data: RunArrays, supply: float, stick_velocity: float, base: dict[str, float], two_stage: bool = True
) -> _Fit:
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
    return _solve(residual, start, bounds, instruments if two_stage else None)


def segments(data: RunArrays, shortest: int = 10) -> list[slice]:
    """The gap-free stretches (x4 and u present) of at least ``shortest`` samples."""
    present = np.isfinite(data.x4) & np.isfinite(data.u)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], present.astype(np.int8), [0]])))
    return [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= shortest]


def _simulate_valve(b: FloatArray, a: FloatArray, x4: FloatArray, u: FloatArray) -> FloatArray:
    """x4 of the discrete valve (b, a) driven by u, started on the first recorded samples."""
    order = a.size - 1
    past_y = x4[order - 1 :: -1] if order else np.empty(0)
    past_u = u[order - 1 :: -1] if order else np.empty(0)
    zi = lfiltic(b, a, past_y, past_u)
    out, _ = lfilter(b, a, u[order:], zi=zi)
    return np.concatenate([x4[:order], out])


def _valve_residual(b: FloatArray, a: FloatArray, data: RunArrays, parts: list[slice]) -> FloatArray:
    """Simulated minus measured x4 over every gap-free stretch (each started on its own samples)."""
    return np.concatenate([_simulate_valve(b, a, data.x4[p], data.u[p]) - data.x4[p] for p in parts])


def first_order_valve(ka: float, tau: float, period: float) -> tuple[FloatArray, FloatArray]:
    """ZOH of eq. (7): x4[k+1] = e x4[k] + Ka (1 - e) u[k], e = exp(-T / tau), as lfilter (b, a)."""
    e = math.exp(-period / tau)
    return np.array([0.0, ka * (1.0 - e)]), np.array([1.0, -e])


def second_order_valve(an: float, bn: float, cn: float, period: float) -> tuple[FloatArray, FloatArray]:
    """ZOH of eq. (6) as lfilter (b, a) from x4 to u (exact for a held input)."""
    from scipy.signal import cont2discrete  # noqa: PLC0415

    system = (np.array([[0.0, 1.0], [-an, -bn]]), np.array([[0.0], [cn]]), np.array([[1.0, 0.0]]), 0.0)
    ad, bd, cd, dd, _ = cont2discrete(system, period, method="zoh")
    from scipy.signal import ss2tf  # noqa: PLC0415

    num, den = ss2tf(ad, bd, cd, dd)
    return np.asarray(num[0], dtype=float), np.asarray(den, dtype=float)


def _arx(data: RunArrays, order: int) -> tuple[FloatArray, FloatArray]:
    """Linear ARX x4[k] = sum a_i x4[k-i] + sum b_i u[k-i] (equation error), as lfilter (b, a)."""
    n = data.t.size
    rows = [data.x4[order - i : n - i] for i in range(1, order + 1)]
    rows += [data.u[order - i : n - i] for i in range(1, order + 1)]
    columns = np.column_stack(rows)
    target = data.x4[order:]
    ok = np.isfinite(columns).all(axis=1) & np.isfinite(target)
    coef, *_ = np.linalg.lstsq(columns[ok], target[ok], rcond=None)
    a = np.concatenate([[1.0], -coef[:order]])
    b = np.concatenate([[0.0], coef[order:]])
    return b, a


def arx_valve_parameters(b: FloatArray, a: FloatArray, period: float) -> tuple[float, float, float]:
    """(an, bn, cn) of eq. (6) from a second-order ARX: the poles s = ln(z)/T and the DC gain."""
    poles = np.log(np.roots(a).astype(complex)) / period
    an = float(np.real(poles[0] * poles[1]))
    bn = float(-np.real(poles[0] + poles[1]))
    gain = float(np.sum(b) / np.sum(a))
    return an, bn, gain * an


VALVE_FIRST = ("Ka", "tau")
VALVE_SECOND = ("an", "bn", "cn")


def fit_valve(data: RunArrays, base: dict[str, float]) -> tuple[_Fit, _Fit, dict[str, float]]:
    """Eqs. (7) and (6) by output error on x4; returns both fits and the ARX start values."""
    period = data.period
    b2, a2 = _arx(data, 2)
    try:
        an0, bn0, cn0 = arx_valve_parameters(b2, a2, period)
        if not (an0 > 0 and bn0 > 0 and cn0 > 0):
            raise ValueError
    except (ValueError, FloatingPointError):
        an0, bn0, cn0 = base["an"], base["bn"], base["cn"]
    b1, a1 = _arx(data, 1)
    pole = -a1[1]
    tau0 = -period / math.log(pole) if 0.0 < pole < 1.0 else base["tau"]
    ka0 = float(np.sum(b1) / np.sum(a1)) if 0.0 < pole < 1.0 else base["Ka"]

    parts = segments(data)

    def residual_first(p: FloatArray) -> FloatArray:
        b, a = first_order_valve(p[0], p[1], period)
        return np.asarray(_valve_residual(b, a, data, parts), dtype=float)

    def residual_second(p: FloatArray) -> FloatArray:
        b, a = second_order_valve(p[0], p[1], p[2], period)
        return np.asarray(_valve_residual(b, a, data, parts), dtype=float)

    inf = np.inf
    first = _solve(residual_first, np.array([ka0, tau0]), ([1e-6, 1e-5], [inf, 1.0]))
    second = _solve(residual_second, np.array([an0, bn0, cn0]), ([1.0, 0.0, 1e-6], [inf, inf, inf]))
    arx = {"an_arx": an0, "bn_arx": bn0, "cn_arx": cn0, "Ka_arx": ka0, "tau_arx": tau0}
    return first, second, arx


# --- the whole identification -------------------------------------------------------------------------


def identify_arrays(data: RunArrays, base: dict[str, Any], two_stage: bool = True) -> Identification:
    """Identify the plant from ``data`` with the base plant file ``base`` (a plant.yaml mapping).

    ``two_stage`` False: plain least squares instead of the two-stage fit (for the benchmark's
    comparison). The base file supplies the piston area, the supply pressure and the
    stick-band half-width (not identified), the start values where needed,
    and the values kept for parameters the run does not excite.
    """
    check_arrays(data)
    nominal = base_values(base)
    plant = base["plant"]
    area = float(plant["piston_area"])
    supply = float(plant["supply_pressure"])
    stick = float(base["disturbance"]["stick_velocity"])
    mechanics = fit_mechanics(data, area, stick, nominal, two_stage)
    pressure = fit_pressure(data, supply, stick, nominal, two_stage)
    first, second, arx = fit_valve(data, nominal)
    present = np.isfinite(data.x1) & np.isfinite(data.x3) & np.isfinite(data.x4) & np.isfinite(data.u)
    result = Identification({}, duration_s=float(np.count_nonzero(present) * data.period))
    missing = int(present.size - np.count_nonzero(present))
    if missing:
        result.warnings.append(
            f"{missing} of {present.size} ticks incomplete in the bag (missing samples); fitted around them"
        )
    for names, fit in (
        (MECHANICS, mechanics),
        (PRESSURE, pressure),
        (VALVE_FIRST, first),
        (VALVE_SECOND, second),
    ):
        for i, name in enumerate(names):
            result.estimates[name] = Estimate(
                name, float(fit.x[i]), float(fit.ci[i]), nominal[name], UNITS[name]
            )
    scale_force = float(np.sqrt(np.nanmean((area * data.x3) ** 2)))
    scale_dx3 = float(np.sqrt(np.nanmean(np.gradient(data.x3, data.period) ** 2)))
    scale_x4 = float(np.sqrt(np.nanmean(data.x4**2)))
    result.fit = {
        "mechanics_rms_N": mechanics.rms,
        "force_rms_N": scale_force,
        "mechanics_nrmse": mechanics.rms / scale_force if scale_force else math.nan,
        "pressure_rms_Pa_per_s": pressure.rms,
        "pressure_nrmse": pressure.rms / scale_dx3 if scale_dx3 else math.nan,
        "valve_first_order_rms_m": first.rms,
        "valve_second_order_rms_m": second.rms,
        "valve_first_order_nrmse": first.rms / scale_x4 if scale_x4 else math.nan,
        "valve_second_order_nrmse": second.rms / scale_x4 if scale_x4 else math.nan,
        **arx,
    }
    velocity, noise = friction_velocity(data.x2)
    keep = slip_mask(velocity, stick + 2.0 * noise) & complete_rows(data)
    result.fit["velocity_noise_m_per_s"] = noise_level(data.x2)
    result.fit["slip_edge_m_per_s"] = STICK_MARGIN * (stick + 2.0 * noise)
    _wrap_phase(result)
    _flag_unexcited(result, mechanics, stick)
    _flag_fit_quality(result, mechanics, pressure, first, second)
    if data.velocity_derived:
        result.warnings.append("no piston velocity recorded: x2 is the derivative of x1 (7-sample cubic fit)")
    result.curves = {
        "t_mechanics": data.t[1:-1][keep],
        "mechanics_residual_N": mechanics.residual,
        "t": data.t[1:-1][keep],
        "pressure_residual_Pa_per_s": pressure.residual,
        "t_valve": np.concatenate([data.t[p] for p in segments(data)]),
        "x4": np.concatenate([data.x4[p] for p in segments(data)]),
        "x4_first_order": np.concatenate([data.x4[p] for p in segments(data)]) + first.residual,
        "x4_second_order": np.concatenate([data.x4[p] for p in segments(data)]) + second.residual,
    }
    return result


def _wrap_phase(result: Identification) -> None:
    phase = result.estimates["load_phase"]
    wrapped = (phase.value + math.pi) % (2 * math.pi) - math.pi
    result.estimates["load_phase"] = Estimate(
        phase.name,
        wrapped,
        phase.ci,
        phase.base,
        phase.unit,
        note="not in the plant file (M(t) has no phase)",
    )


SECOND_ORDER_SOURCE = "second-order valve fit, eq. (6)"
FIT_PARTS = (
    ("mechanics fit, eq. (2)", MECHANICS, "mechanics_nrmse", POOR_FIT_NRMSE_EQUATION_ERROR),
    ("pressure fit, eq. (5)", PRESSURE, "pressure_nrmse", POOR_FIT_NRMSE_EQUATION_ERROR),
    ("first-order valve fit, eq. (7)", VALVE_FIRST, "valve_first_order_nrmse", POOR_FIT_NRMSE_OUTPUT_ERROR),
    (SECOND_ORDER_SOURCE, VALVE_SECOND, "valve_second_order_nrmse", POOR_FIT_NRMSE_OUTPUT_ERROR),
)
"""(label, parameters, fit statistic, poor-fit threshold) of the four fits."""


def _flag_fit_quality(result: Identification, *fits: _Fit) -> None:
    """Name each estimate that ended on a bound of its fit or comes from a fit that describes its data
    poorly, and hand the design model's Ka, tau the second-order valve's when that one is trusted.

    The first-order valve (7) of the design model is a fit to the recorded spool; when the command
    carries content the valve's second order filters (a chattering command, measured on a rig of 3x
    the mass: nrmse 0.75), the first-order fit stretches tau to filter it (10 ms against 1.7 ms) and a
    design for it is far worse than the nominal one. The second-order fit (6) then still describes the
    valve; the first-order model with its DC gain and its mean delay (the first moment of the impulse
    response, -G'(0)/G(0)) is Ka = cn/an, tau = bn/an.
    """
    for (label, names, statistic, threshold), fit in zip(FIT_PARTS, fits, strict=True):
        nrmse = result.fit[statistic]
        poor = not (math.isfinite(nrmse) and nrmse <= threshold)
        result.fit_quality[statistic.removesuffix("_nrmse")] = "poor" if poor else "good"
        if poor:
            result.warnings.append(
                f"{label} describes its data poorly: nrmse {nrmse:.3g} (above {threshold:g}); "
                f"{', '.join(names)} are not used as estimated"
            )
        for i, name in enumerate(names):
            on_bound = bool(fit.at_bound[i]) and name != "load_phase"  # the phase is periodic
            if on_bound:
                result.warnings.append(
                    f"{name} ended on a bound of its fit: {fit.x[i]:.4g} {UNITS[name]}; not used as estimated"
                )
            if on_bound or poor:
                result.estimates[name] = replace(result.estimates[name], on_bound=on_bound, poor_fit=poor)
    e = result.estimates
    if all(e[name].trusted for name in VALVE_FIRST):
        return
    if all(e[name].trusted for name in VALVE_SECOND):
        an, bn, cn = (e[name].value for name in VALVE_SECOND)
        derived = {"Ka": cn / an, "tau": bn / an}
        for name in VALVE_FIRST:
            e[name] = replace(e[name], derived=derived[name], derived_from=SECOND_ORDER_SOURCE)
        result.warnings.append(
            f"Ka, tau written from the second-order valve fit: Ka = cn/an = {derived['Ka']:.4g}, "
            f"tau = bn/an = {derived['tau']:.4g} s (the first-order model with its DC gain and mean delay)"
        )
    else:
        for name in VALVE_FIRST:  # one model: a trusted Ka does not go with the base tau
            e[name] = replace(e[name], derived=e[name].base, derived_from="base value")
        result.warnings.append(
            "Ka, tau kept at the base values: neither valve fit is trusted "
            f"(base Ka {e['Ka'].base:.4g}, tau {e['tau'].base:.4g} s)"
        )


def _flag_unexcited(result: Identification, mechanics: _Fit, stick_velocity: float) -> None:
    for name, estimate in list(result.estimates.items()):
        if name == "load_phase":
            continue
        if not (math.isfinite(estimate.ci) and estimate.relative_ci <= EXCITED_RELATIVE_CI):
            result.estimates[name] = Estimate(
                name,
                estimate.value,
                estimate.ci,
                estimate.base,
                estimate.unit,
                excited=False,
                note="not excited by this run; the plant file keeps the base value",
            )
            result.warnings.append(
                f"{name} not excited by this run: {estimate.value:.4g} +- {estimate.ci:.3g} {estimate.unit} "
                f"(interval wider than {EXCITED_RELATIVE_CI * 100:.0f} % of the value); kept at the base "
                f"value {estimate.base:.4g}"
            )
    body = ("m", "ks", "bd")
    for i in range(3):
        for j in range(i + 1, 3):
            rho = mechanics.correlation[i, j]
            if math.isfinite(rho) and abs(rho) > SEPARATION_CORRELATION:
                result.warnings.append(
                    f"the run cannot separate {body[i]} and {body[j]} (estimates correlated {rho:+.4f}); "
                    "excite more frequencies (eh_reference kind 'excitation')"
                )
    # Inside the left-out band the Stribeck hump is not seen; when it has decayed to a few percent
    # at the edge of the kept data, Fs and vs trade off (a large Fs with a small vs fits alike).
    vs = result.estimates["stribeck_velocity"].value
    seen = math.exp(-max(result.fit.get("slip_edge_m_per_s", 0.0) - stick_velocity, 0.0) / vs)
    if seen < HUMP_SEEN and result.estimates["static_friction"].excited:
        for name in ("static_friction", "stribeck_velocity"):
            e = result.estimates[name]
            result.estimates[name] = Estimate(
                name,
                e.value,
                e.ci,
                e.base,
                e.unit,
                excited=False,
                note=f"not resolved: {'the plant file keeps the base value'}",
            )
            result.warnings.append(
                f"{name} not resolved by this run: {e.value:.4g} {e.unit}, but the Stribeck hump has "
                f"decayed to {seen * 100:.1f} % where the kept data begin (|x2| > "
                f"{result.fit['slip_edge_m_per_s']:.3g} m/s, widened for the velocity noise); kept at the "
                f"base value {e.base:.4g}"
            )
    amplitude = result.estimates["load_amplitude"]
    floor = max(3.0 * amplitude.ci, LOAD_FLOOR * result.fit["force_rms_N"])
    if amplitude.excited and amplitude.value < floor:
        result.estimates["load_amplitude"] = Estimate(
            amplitude.name, amplitude.value, amplitude.ci, amplitude.base, amplitude.unit, excited=False
        )
        result.warnings.append(
            f"load_amplitude not resolved: {amplitude.value:.3g} N is below {floor:.3g} N (3x its interval, "
            f"or {LOAD_FLOOR:g} of the RMS of La x3); kept at the base value {amplitude.base:.4g} N"
        )
    if not result.estimates["load_amplitude"].excited and result.estimates["load_frequency"].excited:
        e = result.estimates["load_frequency"]
        result.estimates["load_frequency"] = Estimate(
            e.name, e.value, e.ci, e.base, e.unit, excited=False, note="no load sine to time"
        )
        result.warnings.append(
            f"load_frequency not resolved: the load's sine is not seen (amplitude not excited); kept at "
            f"the base value {e.base:.4g} rad/s"
        )
    if result.estimates["load_amplitude"].excited and not result.estimates["load_frequency"].excited:
        result.warnings.append("load_frequency not resolved: the run is shorter than a few load periods")


# --- bags and plant files -----------------------------------------------------------------------------


def arrays_from_bag(bag: Path | str, progress: bool = True) -> RunArrays:
    """The run of a bag on the command ticks; BagError naming each topic that is missing.

    Read by the streaming reader (:func:`eh_bag.stream.run_arrays`): an even grid of the
    controller's ticks, a missing tick a NaN row; in lockstep only the sample the controller answered
    (stamped exactly at the tick), in real time the newest one at or before it.
    """
    from eh_bag.stream import run_arrays  # noqa: PLC0415

    data: RunArrays = run_arrays(bag, progress)
    try:
        check_arrays(data)
    except BagError as err:
        raise BagError(f"{bag}: {err}") from None
    return data


VELOCITY_WINDOW = 7
"""Savitzky-Golay window [samples] (cubic) of the velocity derived from x1 when x2 is not recorded."""


def velocity_from_position(position: FloatArray, period: float) -> FloatArray:
    """x2 [m/s] from the sampled x1 [m]: the derivative of a local cubic fit over 7 samples."""
    from scipy.signal import savgol_filter  # noqa: PLC0415

    finite = np.isfinite(position)
    out = np.full(position.size, math.nan)
    if np.count_nonzero(finite) > VELOCITY_WINDOW:
        filled = np.interp(np.arange(position.size), np.flatnonzero(finite), position[finite])
        out = np.asarray(savgol_filter(filled, VELOCITY_WINDOW, 3, deriv=1, delta=period), dtype=float)
        out[~finite] = math.nan
    return out


def load_base(path: Path | str | None) -> dict[str, Any]:
    """The base plant file as a mapping (validated as a SimulationConfig); package default when None."""
    from eh_msgs_py.params import ParameterError, to_mapping  # noqa: PLC0415
    from eh_plant_sim.core.parameters import load_simulation_config  # noqa: PLC0415

    try:
        return to_mapping(load_simulation_config(path))
    except ParameterError as err:
        raise BagError(str(err)) from None


def plant_document(result: Identification, base: dict[str, Any]) -> dict[str, Any]:
    """The base plant mapping with the identified values in place (scale factors reset to 1)."""
    document = {key: (dict(value) if isinstance(value, dict) else value) for key, value in base.items()}
    for name, (section, key) in PLANT_FIELDS.items():
        document[section][key] = float(result.value(name))
    document["disturbance"]["load_scale"] = 1.0
    document["disturbance"]["friction_scale"] = 1.0
    return document


def write_plant_yaml(result: Identification, base: dict[str, Any], path: Path, source: str) -> None:
    """Write the identified plant in the schema of eh_plant_sim/config/plant.yaml (validated first)."""
    from eh_msgs_py.params import ParameterError, from_mapping  # noqa: PLC0415
    from eh_plant_sim.core.parameters import SimulationConfig  # noqa: PLC0415

    document = plant_document(result, base)
    try:
        from_mapping(SimulationConfig, document)
    except ParameterError as err:
        raise BagError(f"identified plant is not valid ({err}); nothing written") from None
    lines = [
        f"# Plant identified by `eh-bag identify` from {source} ({result.duration_s:.1f} s).",
        "# Schema of eh_plant_sim/config/plant.yaml. 95 % intervals of the estimates:",
    ]
    for estimate in result.estimates.values():
        flags = ", ".join(estimate.flags).upper()
        flag = (
            ""
            if estimate.trusted and estimate.derived is None
            else f"  ({flags or 'ESTIMATE'}: {_written(estimate)})"
        )
        lines.append(f"#   {estimate.name}: {estimate.value:.6g} +- {estimate.ci:.3g} {estimate.unit}{flag}")
    lines.append("# fits: " + ", ".join(f"{part} {quality}" for part, quality in result.fit_quality.items()))
    lines += [f"# warning: {w}" for w in result.warnings]
    if result.design_check is not None:
        lines += [f"# {line}" for line in result.design_check.lines()]
    text = "\n".join(lines) + "\n" + yaml.safe_dump(document, sort_keys=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def _written(estimate: Estimate) -> str:
    """What the plant file gets for an untrusted estimate, in words."""
    if estimate.derived is not None:
        return f"{estimate.derived:.6g} from the {estimate.derived_from} written"
    return "base value kept"


def format_identification(result: Identification) -> str:
    """The estimates, intervals, base values, the values written, fit quality and warnings as text."""
    lines = [
        f"identified from {result.duration_s:.1f} s:",
        f"  {'parameter':<18} {'estimate':>12}  {'95 % CI':>10}  {'base':>10}  {'written':>12}  unit",
    ]
    for e in result.estimates.values():
        mark = "" if e.trusted else "  " + ", ".join(e.flags).upper()
        if e.derived is not None:
            mark += f"  (written from the {e.derived_from})"
        written = e.written if e.name in PLANT_FIELDS else math.nan
        lines.append(
            f"  {e.name:<18} {e.value:>12.5g}  {e.ci:>10.3g}  {e.base:>10.5g}  {written:>12.5g}  "
            f"{e.unit}{mark}"
        )
    fit = result.fit
    lines.append(
        f"fit: mechanics nrmse {fit['mechanics_nrmse']:.3g}, pressure nrmse {fit['pressure_nrmse']:.3g}, "
        f"valve nrmse {fit['valve_first_order_nrmse']:.3g} (first order) / "
        f"{fit['valve_second_order_nrmse']:.3g} (second order)"
    )
    lines.append("fits: " + ", ".join(f"{part} {quality}" for part, quality in result.fit_quality.items()))
    lines += [f"warning: {w}" for w in result.warnings]
    if result.design_check is not None:
        lines += result.design_check.lines()
    return "\n".join(lines)


def plot_identification(result: Identification, path: Path) -> None:
    """Residuals of the two equation-error fits and the spool against both valve models."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    c = result.curves
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    axes[0].plot(c["t_mechanics"], c["mechanics_residual_N"], ".", ms=1)
    axes[0].set_ylabel("eq. (2) residual [N]")
    axes[1].plot(c["t"], c["pressure_residual_Pa_per_s"], ".", ms=1)
    axes[1].set_ylabel("eq. (5) residual [Pa/s]")
    axes[2].plot(c["t_valve"], c["x4"] * 1e3, lw=0.8, label="measured")
    axes[2].plot(c["t_valve"], c["x4_first_order"] * 1e3, lw=0.6, label="eq. (7), first order")
    axes[2].plot(c["t_valve"], c["x4_second_order"] * 1e3, lw=0.6, ls="--", label="eq. (6), second order")
    axes[2].set_ylabel("spool x4 [mm]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper right")
    fig.suptitle("eh-bag identify: fit residuals and spool simulation")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def identify_bag(
    bag: Path | str,
    base_path: Path | str | None = None,
    out: Path | None = None,
    plot: Path | None = None,
    progress: bool = True,
    check: bool = True,
    controller: str = "bcsm-hinf",
    preset: str | None = None,
) -> Identification:
    """``eh-bag identify``: read, identify, check the design (``check``: the nominal and the identified
    design of ``controller``/``preset`` on the identified plant, :mod:`eh_bag.design_check`), then
    (only when all of that worked) write the files."""
    base = load_base(base_path)
    data = arrays_from_bag(bag, progress)
    try:
        result = identify_arrays(data, base)
    except BagError as err:
        raise BagError(f"{bag}: {err}") from None
    except (np.linalg.LinAlgError, ValueError) as err:
        raise BagError(f"{bag}: the fit failed ({' '.join(str(err).split())})") from None
    if check:
        from eh_bag.design_check import check_design  # noqa: PLC0415
        from eh_msgs_py.params import ParameterError  # noqa: PLC0415

        try:
            result.design_check = check_design(plant_document(result, base), controller, preset)
        except ParameterError as err:
            raise BagError(f"design check: {err}") from None
    if out is not None:
        write_plant_yaml(result, base, out, str(bag))
    if plot is not None:
        plot_identification(result, plot)
    return result


def identification_document(result: Identification) -> dict[str, Any]:
    """The result as a JSON-ready mapping (estimates, warnings, fit statistics)."""
    return {
        "duration_s": result.duration_s,
        "estimates": {
            e.name: {
                "value": e.value,
                "ci95": e.ci,
                "base": e.base,
                "unit": e.unit,
                "excited": e.excited,
                "on_bound": e.on_bound,
                "poor_fit": e.poor_fit,
                "trusted": e.trusted,
                **({"written": e.written, "source": e.source} if e.name in PLANT_FIELDS else {}),
                **({"note": e.note} if e.note else {}),
            }
            for e in result.estimates.values()
        },
        "warnings": list(result.warnings),
        "fit": dict(result.fit),
        "fit_quality": dict(result.fit_quality),
        **({"design_check": result.design_check.document()} if result.design_check is not None else {}),
    }
