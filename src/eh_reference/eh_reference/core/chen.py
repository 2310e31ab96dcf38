"""The Chen-attractor reference of eq. (10) with exact derivatives to fourth order.

Eq. (10), in unscaled attractor units, with a = 35, b = 3, c = 28:

    r' = a (y - r),   y' = (c - a) r - r z + c y,   z' = r y - b z

The published reference is ``offset + scale * r`` (the paper scales all
states by 0.002 to fit the actuator stroke); its k-th derivative is
``scale * r^(k)``.

Derivatives. They follow from the ODE by the chain rule, evaluated at the
integrated state (no numerical differentiation). Differentiating eq. (10)
term by term, with ``f = c - a``:

    r''   = a (y' - r'),     y''  = f r' - r' z - r z' + c y',     z'' = r' y + r y' - b z'
    r'''  = a (y'' - r''),   y''' = f r'' - r'' z - 2 r' z' - r z'' + c y''
    r'''' = a (y''' - r''')

Substituting the lines above into each other gives the closed forms in
(r, y, z); evaluating them in this nested order is exact and cheaper.

Integration. Classical fourth-order Runge-Kutta at the fixed internal step
``chen_step`` (default 1e-4 s) on the grid ``tau_k = k h`` after the
start time; a sample between grid points takes one RK4 step of the
fraction ``tau - tau_k`` from the grid state, so every sample time is
served without interpolation and consecutive 1 ms samples advance the
integrator incrementally (about ten steps per call).

Measured with ``.venv/bin/python -m eh_reference.core.measure``: halving
the step (same on-attractor start state, h = 1e-4 s against 5e-5 s, 1 ms
samples) changes r by at most 1e-13 m over the first 1 s and 1.4e-7 m over
10 s (the fourth derivative by 8e-8 and 0.11 m/s^4); h = 2e-4 s changes
it 16 times more over 1 s, as fourth order predicts. The growth with the horizon is the
attractor's own sensitivity (largest Lyapunov exponent about 2 1/s; two
runs part ways completely after about 30 s), not a property of the method:
what matters for tracking is that r and its derivatives are a consistent,
smooth solution of eq. (10). One 1 ms sample costs about 4 us.

The kernels are compiled with numba (cached on disk; no fastmath, so the
result is bitwise reproducible run to run).

Time. Samples may come in any order: a time before the integrator's
current grid point restarts the integration from the nearest checkpoint
(one kept every second of reference time), so the value at a given time
never depends on the order of the calls. Times before ``start_time``
raise ValueError.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
import numpy as np
import numpy.typing as npt

from eh_msgs_py.samples import ReferenceSample

from .config import ReferenceConfig
from .timebase import check_time

_F = TypeVar("_F", bound=Callable[..., Any])

_CHECKPOINT_INTERVAL = 1.0
"""Reference time [s] between kept integrator states (bounds the cost of a backward sample)."""


def _jit(func: _F) -> _F:
    """Compile ``func`` in nopython mode, cached on disk, without fastmath (reproducible)."""
    return cast(_F, numba.njit(cache=True)(func))


@_jit
def _rk4_step(
    x: float, y: float, z: float, h: float, a: float, b: float, c: float
) -> tuple[float, float, float]:
    """One classical RK4 step of eq. (10) of length ``h`` [s] from (x, y, z)."""
    f = c - a
    k1x = a * (y - x)
    k1y = f * x - x * z + c * y
    k1z = x * y - b * z
    hh = 0.5 * h
    x2 = x + hh * k1x
    y2 = y + hh * k1y
    z2 = z + hh * k1z
    k2x = a * (y2 - x2)
    k2y = f * x2 - x2 * z2 + c * y2
    k2z = x2 * y2 - b * z2
    x3 = x + hh * k2x
    y3 = y + hh * k2y
    z3 = z + hh * k2z
    k3x = a * (y3 - x3)
    k3y = f * x3 - x3 * z3 + c * y3
    k3z = x3 * y3 - b * z3
    x4 = x + h * k3x
    y4 = y + h * k3y
    z4 = z + h * k3z
    k4x = a * (y4 - x4)
    k4y = f * x4 - x4 * z4 + c * y4
    k4z = x4 * y4 - b * z4
    h6 = h / 6.0
    return (
        x + h6 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
        y + h6 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y),
        z + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z),
    )


@_jit
def _advance(state: npt.NDArray[np.float64], steps: int, h: float, a: float, b: float, c: float) -> None:
    """Advance ``state`` (x, y, z) in place by ``steps`` RK4 steps of ``h`` [s]."""
    x = state[0]
    y = state[1]
    z = state[2]
    for _ in range(steps):
        x, y, z = _rk4_step(x, y, z, h, a, b, c)
    state[0] = x
    state[1] = y
    state[2] = z


@_jit
def _derivatives(
    x: float, y: float, z: float, a: float, b: float, c: float
) -> tuple[float, float, float, float, float]:
    """(r, r', r'', r''', r'''') of eq. (10) at state (x, y, z), unscaled (chain rule, see module doc)."""
    f = c - a
    x1 = a * (y - x)
    y1 = f * x - x * z + c * y
    z1 = x * y - b * z
    x2 = a * (y1 - x1)
    y2 = f * x1 - x1 * z - x * z1 + c * y1
    z2 = x1 * y + x * y1 - b * z1
    x3 = a * (y2 - x2)
    y3 = f * x2 - x2 * z - 2.0 * x1 * z1 - x * z2 + c * y2
    x4 = a * (y3 - x3)
    return x, x1, x2, x3, x4


@_jit
def _advance_and_sample(
    state: npt.NDArray[np.float64], params: npt.NDArray[np.float64], steps: int, fraction: float
) -> tuple[float, float, float, float, float]:
    """Advance the grid state by ``steps`` steps, then r..r'''' [m, m/s^k] ``fraction`` [s] past it.

    ``params`` is (h [s], a, b, c, scale [m], offset [m]): one array rather
    than six arguments because numba's per-call dispatch cost grows with the
    number of arguments.
    """
    h, a, b, c, scale, offset = params[0], params[1], params[2], params[3], params[4], params[5]
    _advance(state, steps, h, a, b, c)
    x, y, z = _rk4_step(state[0], state[1], state[2], fraction, a, b, c)
    r, r1, r2, r3, r4 = _derivatives(x, y, z, a, b, c)
    return offset + scale * r, scale * r1, scale * r2, scale * r3, scale * r4


class ChenReference:
    """The scaled Chen attractor of eq. (10) started on the attractor at ``start_time`` [s].

    At construction the seed ``config.chen_seed`` is integrated for
    ``config.chen_warm_up_time`` [s]; the state reached, ``initial_state``
    (unscaled r, y, z), is the reference at ``tau = t - start_time = 0``.
    No engagement blend here (see :func:`~eh_reference.core.make_reference`).
    """

    def __init__(self, config: ReferenceConfig, start_time: float = 0.0) -> None:
        self.start_time = start_time
        self._h = config.chen_step
        self._params = (config.chen_a, config.chen_b, config.chen_c)
        self._kernel_params = np.array([self._h, *self._params, config.chen_scale, config.offset])
        state = np.array(config.chen_seed, dtype=np.float64)
        _advance(state, round(config.chen_warm_up_time / self._h), self._h, *self._params)
        self.initial_state: tuple[float, float, float] = (float(state[0]), float(state[1]), float(state[2]))
        self._state = state
        self._k = 0
        self._interval = max(1, round(_CHECKPOINT_INTERVAL / self._h))
        self._checkpoints = [state.copy()]

    def sample(self, t: float) -> ReferenceSample:
        """r [m] and r_d1..r_d4 [m/s^k] at time ``t`` [s] (``t >= start_time``)."""
        tau = check_time(t, self.start_time)
        h = self._h
        k = int(tau / h)
        if k < self._k:
            self._restore(k)
        if k >= len(self._checkpoints) * self._interval:
            self._advance_checkpoints(k)
        r, r1, r2, r3, r4 = _advance_and_sample(self._state, self._kernel_params, k - self._k, tau - k * h)
        self._k = k
        return ReferenceSample(t, r, r1, r2, r3, r4)

    def _restore(self, k: int) -> None:
        """Go back to the last checkpoint at or before grid index ``k``."""
        index = k // self._interval
        self._state[:] = self._checkpoints[index]
        self._k = index * self._interval

    def _advance_checkpoints(self, k: int) -> None:
        """Advance through every checkpoint up to grid index ``k``, keeping a copy of each."""
        while (target := len(self._checkpoints) * self._interval) <= k:
            _advance(self._state, target - self._k, self._h, *self._params)
            self._k = target
            self._checkpoints.append(self._state.copy())


__all__ = ["ChenReference"]
