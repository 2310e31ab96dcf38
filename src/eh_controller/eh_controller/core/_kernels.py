"""Compiled (numba) one-period laws of the controllers: the single implementation of the math.

The controller classes (:mod:`.bcsm`, :mod:`.pid`) pack their validated
configuration into a flat float64 array (layout: the ``C_*`` indices) and
keep their internal states in another (``S_*``); the same kernels run
inside compiled closed loops (the robustness sweep) without a second copy
of the law. A Python call costs about 1 us; ``cache=True`` keeps the
compiled code in ``__pycache__`` so only the first run on a machine
compiles (a few seconds).

Status codes returned with u: ``OK``, ``SATURATED`` (the law exceeded
u_max, the command is the bound), ``BAD_INPUT`` (a non-finite input: safe
command, states held), ``BAD_OUTPUT`` (the law produced a non-finite value:
safe command, states held).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_controller.core import _estimator as estimator

FloatArray = npt.NDArray[np.float64]

OK = 0
SATURATED = 1
BAD_INPUT = 2
BAD_OUTPUT = 3

# Block-control law constants (see bcsm.py for the equations).
C_A21 = 0
C_A22 = 1
C_B2 = 2
C_ALPHA = 3
C_BETA = 4
C_GAMMA = 5
C_PS = 6
C_K01 = 7
C_K1 = 8
C_K2 = 9
C_K03 = 10
C_K3 = 11
C_FLOOR = 12
C_HORIZON = 13
C_CONTRACTION = 14
C_UMAX = 15
C_KA_TAU = 16
C_DECAY = 17
C_GAIN_U = 18
C_GAIN_Y = 19
C_SIGN_LAW = 20
C_U0 = 21
C_INTEGRAL = 22
C_DT = 23
C_DOB_GAIN = 24
C_VELOCITY = 25  # the x2 estimator's block (_estimator.E_*) starts here
C_SIZE = C_VELOCITY + estimator.E_SIZE

# Block-control law states.
S_Z01 = 0
S_Z03 = 1
S_SPOOL = 2
S_LAST_X3 = 3
S_LAST_X3_RATE = 4
S_PRESSURE_DISTURBANCE = 5
S_VELOCITY = 6  # the x2 estimator's states (_estimator.V_*)
S_SIZE = S_VELOCITY + estimator.V_SIZE

# PID constants and state.
Q_KP = 0
Q_KI = 1
Q_KD = 2
Q_KFF = 3
Q_UMAX = 4
Q_DT = 5
Q_VELOCITY = 6
Q_SIZE = Q_VELOCITY + estimator.E_SIZE
T_INTEGRAL = 0
T_VELOCITY = 1
T_SIZE = T_VELOCITY + estimator.V_SIZE


@njit(cache=True)
def bcsm_hold(c: FloatArray, s: FloatArray) -> None:
    """A period with the safe command u = 0: integrals frozen, the observer decays with it."""
    if not math.isnan(s[S_SPOOL]):
        s[S_SPOOL] = c[C_DECAY] * s[S_SPOOL]


@njit(cache=True)
def pressure_rate(c: FloatArray, x2: float, x3: float, x4: float) -> float:
    """Nominal x3' of (8) [Pa/s] at the measured state.

    -alpha x2 - beta x3 + gamma sqrt(Ps - sgn(x4) x3) x4, the root floored at the pressure floor.
    """
    ps = c[C_PS]
    root = math.sqrt(max(ps - x3 if x4 >= 0.0 else ps + x3, c[C_FLOOR]))
    return float(-c[C_ALPHA] * x2 - c[C_BETA] * x3 + c[C_GAMMA] * root * x4)


@njit(cache=True)
def transformation(
    c: FloatArray,
    z01: float,
    z03: float,
    delta3: float,
    x1: float,
    x2: float,
    x3: float,
    x4: float,
    r: float,
    r1: float,
    r2: float,
    r3: float,
    r4: float,
) -> tuple[float, float, float, float, float, float]:
    """The Sec. III transformation at one instant: (z1, z3, g, b3, x4d, x4d').

    z4 = b3 x4 + g (28) with b3 = b2 gamma sqrt(Ps - sgn(x4d) x3) (23) on the
    branch of the desired spool x4d = -g / b3; x4d' is its exact time
    derivative along the nominal model (8) with w = 0 and the integrals
    z01' = z1, z03' = z3. ``delta3`` [Pa/s] is the estimated error of the
    pressure equation, added to the model's x3'.
    """
    a21 = c[C_A21]
    a22 = c[C_A22]
    b2 = c[C_B2]
    alpha = c[C_ALPHA]
    beta = c[C_BETA]
    gamma = c[C_GAMMA]
    ps = c[C_PS]
    K01 = c[C_K01]
    k1 = c[C_K1]
    k2 = c[C_K2]
    K03 = c[C_K03]
    K3 = c[C_K3]
    floor = c[C_FLOOR]
    z1 = x1 - r
    z2 = x2 - r1
    # (19): z3 with the known reference terms cancelled.
    z3 = b2 * x3 - a21 * r - a22 * r1 - r2 + K01 * z01 + k1 * z1 + k2 * z2
    # Nominal derivatives of the measured state: model (8) with w = 0.
    x2_d = b2 * x3 - a21 * x1 - a22 * x2
    x3_d = pressure_rate(c, x2, x3, x4) + delta3
    z2_d = x2_d - r2
    # (21): F3 = f3 + d3, so that z3' = F3 + b3(x) x4 - k2 w / m.
    f3 = b2 * (-alpha * x2 - beta * x3 + delta3) - a21 * r1 - a22 * r2 - r3 + K01 * z1 + k1 * z2 + k2 * z2_d
    g = f3 + K03 * z03 + K3 * z3
    towards_positive = g <= 0.0
    pressure_term = ps - x3 if towards_positive else ps + x3
    clamped = pressure_term <= floor
    root_d = math.sqrt(floor if clamped else pressure_term)
    b3 = b2 * gamma * root_d
    x4_des = -g / b3
    # d/dt of F3, g and b3 (needs r3, r4); z3' = b2 x3' + ... = F3 + (the flow term of x3').
    x2_dd = b2 * x3_d - a21 * x2 - a22 * x2_d
    f3_d = b2 * (-alpha * x2_d - beta * x3_d) - a21 * r2 - a22 * r3 - r4 + K01 * z2 + k1 * z2_d
    f3_d += k2 * (x2_dd - r3)
    z3_d = b2 * x3_d - a21 * r1 - a22 * r2 - r3 + K01 * z1 + k1 * z2 + k2 * z2_d
    g_d = f3_d + K03 * z3 + K3 * z3_d
    b3_d = 0.0
    if not clamped:
        b3_d = -b2 * gamma * (x3_d if towards_positive else -x3_d) / (2.0 * root_d)
    x4_des_d = -(g_d + b3_d * x4_des) / b3
    return z1, z3, g, b3, x4_des, x4_des_d


@njit(cache=True)
def bcsm_step(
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
    """One period of the Sec. III law (module docstring of :mod:`.bcsm`); updates ``s`` in place.

    x2 NaN (no velocity sensor): the configured estimator supplies it (:mod:`._estimator`).
    """
    x2 = estimator.velocity(c, C_VELOCITY, s, S_VELOCITY, x1, x2, x3)
    if not math.isfinite(x1 + x2 + x3 + x4 + r + r1 + r2 + r3 + r4):
        bcsm_hold(c, s)
        return 0.0, BAD_INPUT
    u_max = c[C_UMAX]
    decay = c[C_DECAY]
    gain_u = c[C_GAIN_U]
    gain_y = c[C_GAIN_Y]
    x4_hat = s[S_SPOOL]
    if math.isnan(x4_hat):  # first step after reset: the observer starts at the measurement
        x4_hat = x4
    z01 = s[S_Z01]
    z03 = s[S_Z03]
    x3_model = pressure_rate(c, x2, x3, x4)
    # Pressure-equation disturbance estimate (docs/controller.md): the measured x3 increment over the
    # last period minus the model's (trapezoidal) prediction, low-pass filtered. It lumps the errors of
    # alpha, beta, gamma and Ps, which the exact cancellation would otherwise feed back.
    delta3 = s[S_PRESSURE_DISTURBANCE]
    dob_gain = c[C_DOB_GAIN]
    if dob_gain > 0.0 and not math.isnan(s[S_LAST_X3]):
        raw = (x3 - s[S_LAST_X3]) / c[C_DT] - 0.5 * (s[S_LAST_X3_RATE] + x3_model)
        delta3 += dob_gain * (raw - delta3)
    z1, z3, g, _, x4_des, x4_des_d = transformation(c, z01, z03, delta3, x1, x2, x3, x4, r, r1, r2, r3, r4)
    if c[C_SIGN_LAW] != 0.0:
        # (30), (32): z^4 from the observer's spool, u = -u0 / b4(x) sign(z^4) on the branch sgn(x^4).
        ps = c[C_PS]
        root_hat = math.sqrt(max(ps - x3 if x4_hat >= 0.0 else ps + x3, c[C_FLOOR]))
        b3_hat = c[C_B2] * c[C_GAMMA] * root_hat
        amplitude = c[C_U0] / (b3_hat * c[C_KA_TAU])
        u_law = -amplitude if b3_hat * x4_hat + g > 0.0 else amplitude
    else:
        # Discrete-time equivalent control on the observer: x^4[k+1] - x4d[k+1] = rho (x^4[k] - x4d[k]),
        # x4d[k+1] predicted to first order over the horizon (one period plus the lead).
        target = x4_des + c[C_HORIZON] * x4_des_d + c[C_CONTRACTION] * (x4_hat - x4_des)
        u_law = (target - decay * x4_hat - gain_y * x4) / gain_u
    if not math.isfinite(u_law):
        bcsm_hold(c, s)
        return 0.0, BAD_OUTPUT
    status = OK
    u = u_law
    if u_law > u_max:
        u = u_max
        status = SATURATED
    elif u_law < -u_max:
        u = -u_max
        status = SATURATED
    # Sec. IV observer, discretised exactly for u and x4 held over the period.
    s[S_SPOOL] = decay * x4_hat + gain_u * u + gain_y * x4
    s[S_LAST_X3] = x3
    s[S_LAST_X3_RATE] = x3_model
    s[S_PRESSURE_DISTURBANCE] = delta3
    if c[C_INTEGRAL] != 0.0 and status == OK:
        # Anti-windup: conditional integration, the integrals stop while the bound is active.
        s[S_Z01] = z01 + c[C_DT] * z1
        s[S_Z03] = z03 + c[C_DT] * z3
    return u, status


@njit(cache=True)
def pid_step(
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
    """One period of u = kff r' + kp e + ki int(e) + kd (r' - x2), e = r - x1, |u| <= u_max.

    x3, x4, r2..r4 are not used by the law, but a non-finite one means a corrupt sample: safe command.
    x2 NaN (no velocity sensor): the configured estimator supplies it (:mod:`._estimator`).
    """
    x2 = estimator.velocity(c, Q_VELOCITY, s, T_VELOCITY, x1, x2, x3)
    if not math.isfinite(x1 + x2 + x3 + x4 + r + r1 + r2 + r3 + r4):
        return 0.0, BAD_INPUT
    error = r - x1
    u_law = c[Q_KFF] * r1 + c[Q_KP] * error + c[Q_KI] * s[T_INTEGRAL] + c[Q_KD] * (r1 - x2)
    u_max = c[Q_UMAX]
    if u_law > u_max:
        return u_max, SATURATED
    if u_law < -u_max:
        return -u_max, SATURATED
    s[T_INTEGRAL] += c[Q_DT] * error
    return u_law, OK


def new_array(size: int) -> FloatArray:
    """A zeroed constants or state array of ``size`` entries."""
    return np.zeros(size)
