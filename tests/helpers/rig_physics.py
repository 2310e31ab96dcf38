"""What the simulated rig did, read from its own spool samples: the tests judge the plant by its physics.

The servovalve's spool (x4, x5) follows eq. (6), x4' = x5, x5' = -an x4 - bn x5 + cn u, which depends
on nothing but the spool state and the input u. With the ideal sensors of the presets (the spool
position and velocity published exactly, float64) two consecutive spool samples therefore tell what
the valve was driven with in between: the constant u of a period (:func:`applied_commands`), or the
sub-step at which a new command replaced the held one (:func:`landing_substeps`). Both use the
simulator's own integrator (:class:`eh_plant_sim.core.plant.SimulationPlant`, RK4 on its sub-step
grid), so a faithful run reproduces the samples to rounding.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from eh_plant_sim.core.parameters import load_simulation_config
from eh_plant_sim.core.plant import SimulationPlant

FloatArray = npt.NDArray[np.float64]

PERIOD_NS = 1_000_000


class SpoolModel:
    """One control period of the simulator's spool, from a given spool state."""

    def __init__(self) -> None:
        self._plant = SimulationPlant(load_simulation_config())
        self.substeps = self._plant.substeps

    def step(self, x4: float, x5: float, u_held: float, u_new: float, switch: int) -> tuple[float, float]:
        """The spool at the period's end from (x4, x5) at its start, ``u_held`` until sub-step ``switch``."""
        self._plant.reset([0.0, 0.0, 0.0, x4, x5])
        state = self._plant.step_switching(u_held, u_new, switch)
        return float(state[3]), float(state[4])


def _consecutive(stamps_ns: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Indices k of samples whose next sample is one period later (stamps of ROS time near 1.8e9 s are
    float seconds in the simulator: they resolve 256 ns)."""
    return np.flatnonzero(np.abs(np.diff(stamps_ns) - PERIOD_NS) < 2_000)


def applied_commands(
    stamps_ns: npt.ArrayLike, x4: npt.ArrayLike, x5: npt.ArrayLike
) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray]:
    """The constant input u the valve was driven with over each period [t_k, t_k+1] between two
    consecutive spool samples: (t_k [ns], u, residual [m] of the fit, ~1e-12 when u was constant).

    The spool is linear in u: the end state is E0 + u (E1 - E0), E0 and E1 the end states with u = 0
    and u = 1; u is the least-squares fit of the recorded end state (x5 scaled by the period).
    """
    model = SpoolModel()
    t = np.asarray(stamps_ns, dtype=np.int64)
    p, v = np.asarray(x4, dtype=float), np.asarray(x5, dtype=float)
    index = _consecutive(t)
    us, residuals = np.empty(index.size), np.empty(index.size)
    scale = PERIOD_NS * 1e-9
    for j, k in enumerate(index):
        zero = np.array(model.step(p[k], v[k], 0.0, 0.0, 0))
        one = np.array(model.step(p[k], v[k], 1.0, 1.0, 0))
        weights = np.array([1.0, scale])
        direction = (one - zero) * weights
        target = (np.array([p[k + 1], v[k + 1]]) - zero) * weights
        u = float(direction @ target / (direction @ direction))
        us[j] = u
        residuals[j] = float(np.linalg.norm(target - u * direction))
    return t[index], us, residuals


def landing_substeps(
    spool_stamps_ns: npt.ArrayLike,
    x4: npt.ArrayLike,
    x5: npt.ArrayLike,
    command_stamps_ns: npt.ArrayLike,
    u: npt.ArrayLike,
) -> dict[int, int]:
    """Per period t_k (stamp [ns]) whose command u_k changed the input: the sub-step (0..substeps) from
    which u_k drove the spool, the one that reproduces the next spool sample; periods where no sub-step
    reproduces it clearly (the best fit not 100x better than the second) are left out.

    ``command_stamps_ns``: each command's stamp, the sample it answers (the period it was computed in);
    the held input of a period is the command before it.
    """
    model = SpoolModel()
    t = np.asarray(spool_stamps_ns, dtype=np.int64)
    p, v = np.asarray(x4, dtype=float), np.asarray(x5, dtype=float)
    order = np.argsort(np.asarray(command_stamps_ns, dtype=np.int64), kind="stable")
    c_t = np.asarray(command_stamps_ns, dtype=np.int64)[order]
    c_u = np.asarray(u, dtype=float)[order]
    at = {int(s): i for i, s in enumerate(c_t)}
    landed: dict[int, int] = {}
    for k in _consecutive(t):
        i = at.get(int(t[k]))
        if i is None or i == 0:
            continue
        held, new = float(c_u[i - 1]), float(c_u[i])
        if abs(new - held) < 1e-5 * max(abs(new), abs(held), 1e-3):
            continue  # the sub-step does not show
        end = np.array([p[k + 1], v[k + 1] * PERIOD_NS * 1e-9])
        errors = []
        for switch in range(model.substeps + 1):
            x4_end, x5_end = model.step(p[k], v[k], held, new, switch)
            errors.append(float(np.linalg.norm(np.array([x4_end, x5_end * PERIOD_NS * 1e-9]) - end)))
        best = int(np.argmin(errors))
        second = min(e for s, e in enumerate(errors) if s != best)
        if errors[best] * 100.0 < second:
            landed[int(t[k])] = best
    return landed
