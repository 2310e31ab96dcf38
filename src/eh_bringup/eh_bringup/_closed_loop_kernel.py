"""The compiled (numba) closed loop behind :func:`eh_bringup.closed_loop.simulate`.

The loop of :func:`eh_controller.core.closed_loop.run` with the controller's
own kernels and the simulation plant's RK4 kernel. It lives here, where both
packages are at hand (the controller core does not depend on the simulator),
and apart from :mod:`eh_bringup.closed_loop` so that importing that module
does not import numba. ``cache=True``: compiled once per machine.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_controller.core import _kernels as law
from eh_controller.core import delay as delay_law
from eh_plant_sim.core._kernels import advance
from eh_plant_sim.sensors import quantise

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

LAW_BCSM = 0
LAW_PID = 1
LAW_BCSM_DELAY = 2
"""The bcsm law designed for a known command delay (``delay.periods`` > 0, ``eh_controller.core.delay``)."""

BLOW_UP = 1.0
"""|x1 - r| [m] beyond which a run is stopped and counted as diverged."""


@njit(cache=True)
def closed_loop(
    kind: int,
    c: FloatArray,
    s: FloatArray,
    x: FloatArray,
    memory: FloatArray,
    p: FloatArray,
    d: FloatArray,
    substeps: int,
    substep: float,
    per_sample: int,
    design_model: bool,
    references: FloatArray,
    noise: FloatArray,
    steps: FloatArray,
    piston_velocity: bool,
    errors: FloatArray,
    commands: FloatArray,
    delays: IntArray,
) -> int:
    """Run one closed loop in place; return the periods completed (fewer if it diverged).

    ``references`` is (n, 6): t, r, r_d1..r_d4. The plant state ``x`` (5
    values) advances with the plant's RK4 kernel one period per row with the
    held command; ``errors`` and ``commands`` receive x1 - r and
    u at each t_k.

    Readings: with ``noise`` of shape (n, 4) reading k of x_i is
    ``quantise(x_i + noise[k, i], steps[i])`` (the sensor model's own draws,
    :func:`eh_plant_sim.sensors.quantise`); with ``noise`` of shape (0, 4) the law reads the
    true x1..x4. Without
    ``piston_velocity`` the law gets x2 = NaN (it estimates x2).

    ``delays[k]`` is the number of whole periods the command computed at t_k
    takes to reach the plant (all zero: no latency). Over each period the
    plant applies the newest command that has arrived and holds the previous
    one until then, as the real-time simulator does.
    """
    n = int(references.shape[0])
    sensed = noise.shape[0] > 0
    applied = -1
    for k in range(n):
        t = references[k, 0]
        r = references[k, 1]
        r1, r2, r3, r4 = references[k, 2], references[k, 3], references[k, 4], references[k, 5]
        if sensed:
            m1 = quantise(x[0] + noise[k, 0], steps[0])
            m2 = quantise(x[1] + noise[k, 1], steps[1])
            m3 = quantise(x[2] + noise[k, 2], steps[2])
            m4 = quantise(x[3] + noise[k, 3], steps[3])
        else:
            m1, m2, m3, m4 = x[0], x[1], x[2], x[3]
        if not piston_velocity:
            m2 = math.nan
        if kind == LAW_BCSM:
            u, _ = law.bcsm_step(c, s, m1, m2, m3, m4, r, r1, r2, r3, r4)
        elif kind == LAW_BCSM_DELAY:
            u, _ = delay_law.delay_step(c, s, m1, m2, m3, m4, r, r1, r2, r3, r4)
        else:
            u, _ = law.pid_step(c, s, m1, m2, m3, m4, r, r1, r2, r3, r4)
        errors[k] = x[0] - r
        commands[k] = u
        if not abs(errors[k]) < BLOW_UP:
            return k
        newest = k
        while newest > applied and newest + delays[newest] > k:
            newest -= 1
        applied = max(applied, newest)
        held = commands[applied] if applied >= 0 else 0.0
        if not advance(x, memory, held, t, substeps, substep, per_sample, p, d, design_model):
            return k
    return n
