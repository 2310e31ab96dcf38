"""The Sec. III law designed for a known command delay of d periods (compiled, numba).

A hardware driver with a read-update-write cycle applies the command that
answers the sample at t_k at the next period boundary or later: over
[t_k, t_k+1) the valve still receives a command computed d periods before.
The plain law (:func:`eh_controller.core._kernels.bcsm_step`) answers the
state at t_k as if its command acted at once. This law answers the state
the command will meet:

1. The estimates that come from measurements stay on measurements: the
   pressure-equation error delta3 (as in the plain law), the velocity-
   equation error delta2 (the unknown force -w/m of (8), same construction),
   the Sec. IV spool observer x^4, driven now by the command that reaches
   the valve in this period (the oldest pending one, not the new one), and
   the integrals z01, z03 (eqs. (11), (22)) of the measured z1, z3.
2. Prediction over the d pending commands u_k-d .. u_k-1 with the design
   model (8) plus delta2, delta3 (RK4, ``SUBSTEPS`` per period), the spool
   by the second-order servovalve (6) from its measurement and its velocity
   x5 (not measured: reconstructed from the last two spool samples and the
   command applied between them, exact for (6); ``delay.valve:
   first-order`` uses the design model's valve (7) instead), the observer
   x^4 stepped with the same commands, the reference shifted by its Taylor
   series (all five of r..r4, the same instant), and the integrals extended
   over the horizon by the predicted z1, z3: measured past plus predicted
   future, recomputed every period, never stored.
3. The plain law's transformation (19)-(28) and discrete equivalent control
   on z4 evaluated at t_k + d T on the predicted state: the command it gives
   is the one that holds from t_k+d on.

With d = 0 every step above reduces to the plain law (the same operations,
tests/controller/test_controller_delay.py). Constants: the plain law's ``C_*`` then
``D_*`` (from ``C_SIZE`` on); states: ``S_*`` then the ``E_*`` below, the
pending commands last.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_controller.core import _estimator as estimator
from eh_controller.core import _kernels as k
from eh_controller.core.config import MAX_DELAY_PERIODS

FloatArray = npt.NDArray[np.float64]

SUBSTEPS = 4
"""RK4 steps per period of the prediction (0.25 ms at 1 kHz; the hydraulic mode is about 450 rad/s)."""

# Constants after the plain law's.
D_PERIODS = k.C_SIZE
D_DOB2_GAIN = k.C_SIZE + 1
D_AN = k.C_SIZE + 2
D_BN = k.C_SIZE + 3
D_CN = k.C_SIZE + 4
D_FIRST_ORDER_VALVE = k.C_SIZE + 5
"""1: the prediction's spool follows the first-order valve (7) of the design model instead of (6)."""
D_INV_TAU = k.C_SIZE + 6
D_PHI = k.C_SIZE + 7
"""Phi11, Phi12, Phi21, Phi22, Gamma1, Gamma2: the valve (6) over one period with u held (zero-order hold)."""
D_SIZE = D_PHI + 6

# States after the plain law's.
E_LAST_X2 = k.S_SIZE
E_LAST_X2_RATE = k.S_SIZE + 1
E_VELOCITY_DISTURBANCE = k.S_SIZE + 2
E_LAST_X4 = k.S_SIZE + 3
E_LAST_APPLIED = k.S_SIZE + 4
E_SPOOL_VELOCITY = k.S_SIZE + 5
E_PENDING = k.S_SIZE + 6
"""First of MAX_DELAY_PERIODS pending commands, oldest (the one the valve receives now) first."""
E_SIZE = E_PENDING + MAX_DELAY_PERIODS


@njit(cache=True)
def shifted_reference(
    h: float, r: float, r1: float, r2: float, r3: float, r4: float
) -> tuple[float, float, float, float, float]:
    """r..r4 at h [s] later: the Taylor series of the four derivatives (``ReferenceSample.at``)."""
    d3 = r3 + h * r4
    d2 = r2 + h * (r3 + h * r4 / 2.0)
    d1 = r1 + h * (r2 + h * (r3 / 2.0 + h * r4 / 6.0))
    d0 = r + h * (r1 + h * (r2 / 2.0 + h * (r3 / 6.0 + h * r4 / 24.0)))
    return d0, d1, d2, d3, r4


@njit(cache=True)
def model_rates(
    c: FloatArray, x: FloatArray, u: float, delta2: float, delta3: float, out: FloatArray
) -> None:
    """x1'..x5' into ``out``: the design model (8) with the estimated errors delta2 [m/s^2] and
    delta3 [Pa/s], the spool x4, x5 = x4' by the second-order servovalve (6) (or x4 by the
    first-order valve (7), x5 unused, when ``delay.valve`` says so)."""
    out[0] = x[1]
    out[1] = c[k.C_B2] * x[2] - c[k.C_A21] * x[0] - c[k.C_A22] * x[1] + delta2
    out[2] = k.pressure_rate(c, x[1], x[2], x[3]) + delta3
    if c[D_FIRST_ORDER_VALVE] != 0.0:
        out[3] = c[k.C_KA_TAU] * u - c[D_INV_TAU] * x[3]
        out[4] = 0.0
    else:
        out[3] = x[4]
        out[4] = c[D_CN] * u - c[D_AN] * x[3] - c[D_BN] * x[4]


@njit(cache=True)
def predict_period(c: FloatArray, x: FloatArray, u: float, delta2: float, delta3: float) -> None:
    """``x`` (x1..x5) one control period later with u held, in place (RK4, ``SUBSTEPS`` steps)."""
    h = c[k.C_DT] / SUBSTEPS
    k1 = np.empty(5)
    k2 = np.empty(5)
    k3 = np.empty(5)
    k4 = np.empty(5)
    y = np.empty(5)
    for _ in range(SUBSTEPS):
        model_rates(c, x, u, delta2, delta3, k1)
        for i in range(5):
            y[i] = x[i] + 0.5 * h * k1[i]
        model_rates(c, y, u, delta2, delta3, k2)
        for i in range(5):
            y[i] = x[i] + 0.5 * h * k2[i]
        model_rates(c, y, u, delta2, delta3, k3)
        for i in range(5):
            y[i] = x[i] + h * k3[i]
        model_rates(c, y, u, delta2, delta3, k4)
        for i in range(5):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def spool_velocity(c: FloatArray, s: FloatArray, x4: float) -> float:
    """x5 [m/s] at this sample: the valve (6) over the last period from the last spool sample, the
    last estimate and the command applied meanwhile, corrected so that it reproduces the new x4
    (deadbeat: exact for a valve that is (6), after one period)."""
    last = s[E_LAST_X4]
    if math.isnan(last) or c[D_FIRST_ORDER_VALVE] != 0.0:
        return 0.0
    p11, p12, p21, p22, g1, g2 = (
        c[D_PHI],
        c[D_PHI + 1],
        c[D_PHI + 2],
        c[D_PHI + 3],
        c[D_PHI + 4],
        c[D_PHI + 5],
    )
    x5 = s[E_SPOOL_VELOCITY]
    u = s[E_LAST_APPLIED]
    predicted = p11 * last + p12 * x5 + g1 * u
    return float(p21 * last + p22 * x5 + g2 * u + p22 / p12 * (x4 - predicted))


@njit(cache=True)
def block_errors(
    c: FloatArray, z01: float, x1: float, x2: float, x3: float, r: float, r1: float, r2: float
) -> tuple[float, float]:
    """(z1, z3) of (11), (19) at one instant (z3 with the known reference terms cancelled)."""
    z1 = x1 - r
    z2 = x2 - r1
    z3 = c[k.C_B2] * x3 - c[k.C_A21] * r - c[k.C_A22] * r1 - r2 + c[k.C_K01] * z01 + c[k.C_K1] * z1
    return z1, z3 + c[k.C_K2] * z2


@njit(cache=True)
def delay_hold(c: FloatArray, s: FloatArray) -> None:
    """A period on the safe command: integrals frozen; the valve gets the oldest pending command."""
    d = int(c[D_PERIODS])
    applied = s[E_PENDING] if d > 0 else 0.0
    if not math.isnan(s[k.S_SPOOL]):
        s[k.S_SPOOL] = c[k.C_DECAY] * s[k.S_SPOOL] + c[k.C_GAIN_U] * applied
    s[E_LAST_X4] = math.nan  # no spool sample this period: x5 restarts from 0 at the next
    push_command(c, s, 0.0)


@njit(cache=True)
def push_command(c: FloatArray, s: FloatArray, u: float) -> None:
    """The oldest pending command has reached the valve; ``u`` joins the end of the queue."""
    d = int(c[D_PERIODS])
    for i in range(d - 1):
        s[E_PENDING + i] = s[E_PENDING + i + 1]
    if d > 0:
        s[E_PENDING + d - 1] = u


@njit(cache=True)
def delay_step(
    c: FloatArray,
    s: FloatArray,
    x1: float,
    x2: float,
    x3: float,
    x4: float,
    r: float,
    r1: float,
    r2: float,
    r3: float,
    r4: float,
) -> tuple[float, int]:
    """One period of the delay-compensated law (module docstring); updates ``s`` in place.

    x2 NaN (no velocity sensor): the plain law's estimator supplies it (:mod:`._estimator`).
    """
    x2 = estimator.velocity(c, k.C_VELOCITY, s, k.S_VELOCITY, x1, x2, x3)
    if not math.isfinite(x1 + x2 + x3 + x4 + r + r1 + r2 + r3 + r4):
        delay_hold(c, s)
        return 0.0, k.BAD_INPUT
    d = int(c[D_PERIODS])
    dt = c[k.C_DT]
    decay = c[k.C_DECAY]
    gain_u = c[k.C_GAIN_U]
    gain_y = c[k.C_GAIN_Y]
    integral = c[k.C_INTEGRAL] != 0.0
    x4_hat = s[k.S_SPOOL]
    if math.isnan(x4_hat):  # first step after reset: the observer starts at the measurement
        x4_hat = x4
    z01 = s[k.S_Z01]
    z03 = s[k.S_Z03]
    first = math.isnan(s[k.S_LAST_X3])
    # Errors of the pressure and velocity equations from the last measured increments (trapezoidal).
    x3_model = k.pressure_rate(c, x2, x3, x4)
    x2_model = c[k.C_B2] * x3 - c[k.C_A21] * x1 - c[k.C_A22] * x2
    delta3 = s[k.S_PRESSURE_DISTURBANCE]
    if c[k.C_DOB_GAIN] > 0.0 and not first:
        raw = (x3 - s[k.S_LAST_X3]) / dt - 0.5 * (s[k.S_LAST_X3_RATE] + x3_model)
        delta3 += c[k.C_DOB_GAIN] * (raw - delta3)
    delta2 = s[E_VELOCITY_DISTURBANCE]
    if c[D_DOB2_GAIN] > 0.0 and not first:
        raw = (x2 - s[E_LAST_X2]) / dt - 0.5 * (s[E_LAST_X2_RATE] + x2_model)
        delta2 += c[D_DOB2_GAIN] * (raw - delta2)
    x5 = spool_velocity(c, s, x4)
    # The measured z1, z3 (the stored integrals take these only).
    z1_now, z3_now = block_errors(c, z01, x1, x2, x3, r, r1, r2)
    # Prediction over the pending commands: state, observer and integrals at t_k + j T.
    p = np.array((x1, x2, x3, x4, x5))
    q01, q03, spool = z01, z03, x4_hat
    for j in range(d):
        u_j = s[E_PENDING + j]
        if j == 0:
            e1, e3 = z1_now, z3_now
        else:
            rj, rj1, rj2, _, _ = shifted_reference(j * dt, r, r1, r2, r3, r4)
            e1, e3 = block_errors(c, q01, p[0], p[1], p[2], rj, rj1, rj2)
        if integral:
            q01 += dt * e1
            q03 += dt * e3
        spool = decay * spool + gain_u * u_j + gain_y * p[3]
        predict_period(c, p, u_j, delta2, delta3)
    rd, rd1, rd2, rd3, rd4 = shifted_reference(d * dt, r, r1, r2, r3, r4)
    _, _, _, _, x4_des, x4_des_d = k.transformation(
        c, q01, q03, delta3, p[0], p[1], p[2], p[3], rd, rd1, rd2, rd3, rd4
    )
    # The plain law's discrete equivalent control on the observer, at the predicted instant.
    target = x4_des + c[k.C_HORIZON] * x4_des_d + c[k.C_CONTRACTION] * (spool - x4_des)
    u_law = (target - decay * spool - gain_y * p[3]) / gain_u
    if not math.isfinite(u_law):
        delay_hold(c, s)
        return 0.0, k.BAD_OUTPUT
    u_max = c[k.C_UMAX]
    status = k.OK
    u = u_law
    if u_law > u_max:
        u = u_max
        status = k.SATURATED
    elif u_law < -u_max:
        u = -u_max
        status = k.SATURATED
    applied = s[E_PENDING] if d > 0 else u
    s[k.S_SPOOL] = decay * x4_hat + gain_u * applied + gain_y * x4
    s[k.S_LAST_X3] = x3
    s[k.S_LAST_X3_RATE] = x3_model
    s[k.S_PRESSURE_DISTURBANCE] = delta3
    s[E_LAST_X2] = x2
    s[E_LAST_X2_RATE] = x2_model
    s[E_VELOCITY_DISTURBANCE] = delta2
    s[E_LAST_X4] = x4
    s[E_LAST_APPLIED] = applied
    s[E_SPOOL_VELOCITY] = x5
    if integral and status == k.OK:
        s[k.S_Z01] = z01 + dt * z1_now
        s[k.S_Z03] = z03 + dt * z3_now
    push_command(c, s, u)
    return u, status
