"""Compiled (numba) piston-velocity estimators: the single implementation, inside the laws' kernels.

A rig usually measures x1, x3, x4 but not the velocity x2, which every law
here needs. Two estimators, packed into the law's own constants and state
arrays (a block of ``E_SIZE`` constants at offset ``ce``, ``V_SIZE``
states at offset ``se``), so the compiled closed loops of the benchmarks
run them without a second copy:

- ``observer`` (model-based): the mechanical half of the design model (8),
  x1' = x2, x2' = b2 x3 - a21 x1 - a22 x2 + d, with the measured x3 as
  input and the unknown force as a constant acceleration d = -g2 w
  (an extended-state observer). Discretised exactly for x3 held over the
  period (``Ad``, ``Bd``); the gain ``M`` corrects with the new x1 before
  the estimate is used (filtered form), its poles placed by scipy.
- ``levant``: Levant's robust exact differentiator of second order (the
  sliding-mode family of the paper), non-recursive form with the
  coefficients 2, 2.12, 1.1 (Levant 2003) for a bound L on |x1'''|,
  explicit Euler with the second-order Taylor term of Livne and Levant
  (2014) in z0. Model-free: finite-time exact without noise.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]

KIND_MEASURED = 0.0
"""Use the measured x2; a NaN velocity is then a bad input (safe command)."""
KIND_OBSERVER = 1.0
KIND_LEVANT = 2.0

# Constants (relative to the block's offset ce).
E_KIND = 0
E_ALWAYS = 1
E_DT = 2
E_LEVANT0 = 3  # 2 L^(1/3)
E_LEVANT1 = 4  # 2.12 L^(2/3)
E_LEVANT2 = 5  # 1.1 L
E_AD = 6  # 3x3, row-major
E_BD = 15  # 3
E_M = 18  # 3
E_SIZE = 21

# States (relative to the block's offset se).
V_READY = 0
V_Z0 = 1
V_Z1 = 2
V_Z2 = 3
V_SIZE = 4


@njit(cache=True)
def reset(s: FloatArray, se: int) -> None:
    """Forget the estimate: the next call restarts from the measured position at rest."""
    for i in range(V_SIZE):
        s[se + i] = 0.0


@njit(cache=True)
def _sign(value: float) -> float:
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


@njit(cache=True)
def velocity(c: FloatArray, ce: int, s: FloatArray, se: int, x1: float, x2: float, x3: float) -> float:
    """The x2 [m/s] the law uses this period: measured, or estimated from x1 [m] (and x3 [Pa]).

    Estimates when the block's kind is an estimator and x2 is NaN (not
    measured) or ``always`` is set; otherwise returns x2 as it is. The
    estimator state advances only in periods that use it.
    """
    kind = c[ce + E_KIND]
    if kind == KIND_MEASURED or (c[ce + E_ALWAYS] == 0.0 and not math.isnan(x2)):
        return float(x2)
    if not math.isfinite(x1 + x3):
        return math.nan
    if s[se + V_READY] == 0.0:
        s[se + V_READY] = 1.0
        s[se + V_Z0] = x1
        s[se + V_Z1] = 0.0
        s[se + V_Z2] = 0.0
    z0 = s[se + V_Z0]
    z1 = s[se + V_Z1]
    z2 = s[se + V_Z2]
    if kind == KIND_LEVANT:
        dt = c[ce + E_DT]
        e = z0 - x1
        root = math.pow(abs(e), 1.0 / 3.0)
        sign = _sign(e)
        estimate = z1
        s[se + V_Z0] = z0 + dt * (-c[ce + E_LEVANT0] * root * root * sign + z1) + 0.5 * dt * dt * z2
        s[se + V_Z1] = z1 + dt * (-c[ce + E_LEVANT1] * root * sign + z2)
        s[se + V_Z2] = z2 - dt * c[ce + E_LEVANT2] * sign
        return float(estimate)
    # Observer: correct with the new x1 (filtered estimate), then predict the next period.
    innovation = x1 - z0
    m = ce + E_M
    f0 = z0 + c[m] * innovation
    f1 = z1 + c[m + 1] * innovation
    f2 = z2 + c[m + 2] * innovation
    a = ce + E_AD
    b = ce + E_BD
    s[se + V_Z0] = c[a] * f0 + c[a + 1] * f1 + c[a + 2] * f2 + c[b] * x3
    s[se + V_Z1] = c[a + 3] * f0 + c[a + 4] * f1 + c[a + 5] * f2 + c[b + 1] * x3
    s[se + V_Z2] = c[a + 6] * f0 + c[a + 7] * f1 + c[a + 8] * f2 + c[b + 2] * x3
    return float(f1)
