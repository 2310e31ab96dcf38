"""Compiled (numba) right-hand sides and the fixed-step RK4 integrator of the plant.

Kept apart from :mod:`eh_plant_sim.core.plant` so that importing the
parameters, or printing ``--help``, does not import numba. Parameters travel
as flat float64 arrays (layout: the ``P_*`` and ``D_*`` indices below) because
numba compiles plain arrays into tight loops; :mod:`.plant` packs them.

``cache=True`` stores the compiled machine code next to this file in
``__pycache__`` (or, if that directory is not writable, in numba's per-user
cache directory; ``NUMBA_CACHE_DIR`` overrides both), so only the first run
on a machine pays the compilation (about 2 s).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]

# Plant parameter array layout.
P_MASS = 0
P_SPRING = 1
P_DAMPING = 2
P_SUPPLY = 3
P_AREA = 4
P_ALPHA = 5
P_BETA = 6
P_GAMMA = 7
P_KA = 8
P_TAU = 9
P_AN = 10
P_BN = 11
P_CN = 12
P_STOPS_ON = 13
P_STOP_LOWER = 14
P_STOP_UPPER = 15
P_STOP_STIFFNESS = 16
P_STOP_DAMPING = 17
P_SIZE = 18

# Disturbance parameter array layout (switches as 0.0/1.0; scales already applied).
D_LOAD_ON = 0
D_LOAD_OFFSET = 1
D_LOAD_AMPLITUDE = 2
D_LOAD_FREQUENCY = 3
D_FRICTION_ON = 4
D_STATIC = 5
D_COULOMB = 6
D_STRIBECK = 7
D_STICK = 8
D_SIZE = 9

# Friction memory layout: x2 at the last friction sample and the sign of its increment.
F_LAST_VELOCITY = 0
F_INCREMENT_SIGN = 1
F_SIZE = 2


@njit(cache=True)
def friction_force(velocity: float, increment_sign: float, d: FloatArray) -> float:
    """Fr(x2) of eq. (46) [N]; ``increment_sign`` is the sign of the x2 increment over delta."""
    if d[D_FRICTION_ON] == 0.0:
        return 0.0
    band = d[D_STICK]
    excess = d[D_STATIC] - d[D_COULOMB]
    if velocity > band:
        return float(excess * math.exp(-(velocity - band) / d[D_STRIBECK]) + d[D_COULOMB])
    if velocity < -band:
        return float(-excess * math.exp((velocity + band) / d[D_STRIBECK]) - d[D_COULOMB])
    return float(d[D_STATIC] * increment_sign)


@njit(cache=True)
def external_load(time: float, d: FloatArray) -> float:
    """M(t) = offset + amplitude sin(frequency t) [N] of Sec. IV, or 0 when switched off."""
    if d[D_LOAD_ON] == 0.0:
        return 0.0
    return float(d[D_LOAD_OFFSET] + d[D_LOAD_AMPLITUDE] * math.sin(d[D_LOAD_FREQUENCY] * time))


@njit(cache=True)
def rhs(
    time: float,
    x1: float,
    x2: float,
    x3: float,
    x4: float,
    x5: float,
    u: float,
    increment_sign: float,
    p: FloatArray,
    d: FloatArray,
    design_model: bool,
) -> tuple[float, float, float, float, float]:
    """State derivative of the Sec. IV plant, or of eq. (8) when ``design_model``.

    ``increment_sign`` is the latched sign of the friction velocity increment.
    The orifice term uses max(0, Ps - sgn(x4) x3): flow through the valve
    stops, rather than turning imaginary, when the load pressure reaches the
    supply pressure on the open side.
    """
    w = external_load(time, d) + friction_force(x2, increment_sign, d)
    if x4 > 0.0:
        head = p[P_SUPPLY] - x3
    elif x4 < 0.0:
        head = p[P_SUPPLY] + x3
    else:
        head = p[P_SUPPLY]
    flow = p[P_GAMMA] * math.sqrt(max(head, 0.0)) * x4
    dx1 = x2
    if p[P_STOPS_ON] != 0.0 and (x1 > p[P_STOP_UPPER] or x1 < p[P_STOP_LOWER]):
        # The end caps: a stiff, damped contact that only pushes (no pull while the piston leaves).
        beyond = x1 - p[P_STOP_UPPER] if x1 > p[P_STOP_UPPER] else x1 - p[P_STOP_LOWER]
        contact = p[P_STOP_STIFFNESS] * beyond + p[P_STOP_DAMPING] * x2
        w += max(contact, 0.0) if beyond > 0.0 else min(contact, 0.0)
    dx2 = (-p[P_SPRING] * x1 - p[P_DAMPING] * x2 + p[P_AREA] * x3 - w) / p[P_MASS]
    dx3 = -p[P_ALPHA] * x2 - p[P_BETA] * x3 + flow
    if design_model:
        dx4 = (p[P_KA] * u - x4) / p[P_TAU]
        dx5 = 0.0
    else:
        dx4 = x5
        dx5 = -p[P_AN] * x4 - p[P_BN] * x5 + p[P_CN] * u
    return dx1, dx2, dx3, dx4, dx5


@njit(cache=True)
def advance(
    x: FloatArray,
    memory: FloatArray,
    u: float,
    time: float,
    substeps: int,
    step: float,
    substeps_per_sample: int,
    p: FloatArray,
    d: FloatArray,
    design_model: bool,
) -> bool:
    """Advance ``x`` (5 values, in place) by ``substeps`` RK4 steps of ``step`` s with u held.

    At the start of every friction sample interval (every
    ``substeps_per_sample`` sub-steps, the call starting on one) the sign of
    x2(t_k) - x2(t_k - delta) is latched and held over [t_k, t_k + delta):
    the discrete-time increment of eq. (46). The sample instants lie on the
    integration grid, so they do not move when the sub-step is refined. After
    every sub-step the load pressure is projected onto [-Ps, Ps] (pressure
    relief at supply pressure).

    Returns False, leaving ``x`` and ``memory`` untouched, if the state would
    become non-finite.
    """
    x1, x2, x3, x4, x5 = x[0], x[1], x[2], x[3], x[4]
    last_velocity = memory[F_LAST_VELOCITY]
    sign = memory[F_INCREMENT_SIGN]
    supply = p[P_SUPPLY]
    half = 0.5 * step
    for i in range(substeps):
        if i % substeps_per_sample == 0:
            increment = x2 - last_velocity
            sign = 1.0 if increment > 0.0 else (-1.0 if increment < 0.0 else 0.0)
            last_velocity = x2
        t = time + i * step
        a1, a2, a3, a4, a5 = rhs(t, x1, x2, x3, x4, x5, u, sign, p, d, design_model)
        b1, b2, b3, b4, b5 = rhs(
            t + half,
            x1 + half * a1,
            x2 + half * a2,
            x3 + half * a3,
            x4 + half * a4,
            x5 + half * a5,
            u,
            sign,
            p,
            d,
            design_model,
        )
        c1, c2, c3, c4, c5 = rhs(
            t + half,
            x1 + half * b1,
            x2 + half * b2,
            x3 + half * b3,
            x4 + half * b4,
            x5 + half * b5,
            u,
            sign,
            p,
            d,
            design_model,
        )
        e1, e2, e3, e4, e5 = rhs(
            t + step,
            x1 + step * c1,
            x2 + step * c2,
            x3 + step * c3,
            x4 + step * c4,
            x5 + step * c5,
            u,
            sign,
            p,
            d,
            design_model,
        )
        sixth = step / 6.0
        x1 += sixth * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
        x2 += sixth * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
        x3 += sixth * (a3 + 2.0 * b3 + 2.0 * c3 + e3)
        x4 += sixth * (a4 + 2.0 * b4 + 2.0 * c4 + e4)
        x5 += sixth * (a5 + 2.0 * b5 + 2.0 * c5 + e5)
        x3 = min(max(x3, -supply), supply)
    if not (
        math.isfinite(x1)
        and math.isfinite(x2)
        and math.isfinite(x3)
        and math.isfinite(x4)
        and math.isfinite(x5)
    ):
        return False
    x[0], x[1], x[2], x[3], x[4] = x1, x2, x3, x4, x5
    memory[F_LAST_VELOCITY] = last_velocity
    memory[F_INCREMENT_SIGN] = sign
    return True
