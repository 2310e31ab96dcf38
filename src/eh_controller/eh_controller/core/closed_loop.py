"""Offline closed loop: reference, controller (or an open-loop input) and plant, without ROS.

One row per control period k, at t_k = t_0 + k T:

1. the reference is sampled at t_k;
2. the controller reads the plant state at t_k (x1..x4, the measured
   states; x5 is not measured), through the sensor model when one is
   given (``eh_plant_sim.sensors``, the simulator's own; without a
   velocity sensor x2 reaches the controller as NaN, as an empty JointState
   velocity does through the nodes), and the reference sample, and returns
   u_k (or the open-loop input function gives u_k = u(t_k));
3. the row (t_k, reference, state at t_k, u_k) is recorded;
4. the plant advances from t_k to t_k + T with u_k held (zero-order hold).

No wall-clock dependence and only seeded randomness (the sensor noise):
the same inputs give the same trace, bit for bit. The trace holds the true
state; the errors are those of the true x1.

It lives in the controller's core because it needs only the controller
protocol and the contract's samples (plant, reference and sensors are
protocols), so ``eh-sim`` (eh_bringup) and ``eh-bag replay`` (eh_bag) share
it without eh_bag depending on eh_bringup; ``eh_bringup.closed_loop``
re-exports it.

The benchmarks' variants are options of this one loop (a per-period command
delay, the reference's age, a command landing mid-period, stalled periods);
its compiled twin for the Monte Carlo and tuning runs, with the laws' and the
simulation plant's kernels, is ``eh_bringup.closed_loop.simulate``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, cast

import numpy as np
import numpy.typing as npt

from eh_controller.core.base import Controller
from eh_msgs_py.samples import Measurement, ReferenceSample

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

CSV_COLUMNS = ("t", "r", "r_d1", "r_d2", "r_d3", "r_d4", "x1", "x2", "x3", "x4", "x5", "u")
"""Columns of a trace, in CSV order: t [s], r [m], r_d1..r_d4 [m/s^k], x1 [m], x2 [m/s],
x3 [Pa], x4 [m], x5 [m/s] (NaN for the four-state design model), u [-]."""

_PROGRESS_CHUNK = 1000
"""Periods between progress-bar updates (keeps the bar's cost out of the loop)."""
_PROGRESS_MIN_PERIODS = 10_000
"""Runs shorter than this (10 s at 1 kHz, well under a second of wall time) show no bar."""


class Plant(Protocol):
    """What the loop needs of a plant (:class:`eh_plant_sim.core.SimulationPlant` and the design model)."""

    @property
    def time(self) -> float:
        """Plant time [s]."""
        ...

    @property
    def state(self) -> FloatArray:
        """Copy of the state: x1 [m], x2 [m/s], x3 [Pa], x4 [m] (and x5 [m/s])."""
        ...

    @property
    def control_period(self) -> float:
        """Zero-order-hold period of one step [s]."""
        ...

    def step(self, u: float) -> FloatArray:
        """Advance one control period with ``u`` held; return the new state."""
        ...


class SwitchingPlant(Plant, Protocol):
    """A plant that can switch its input during a period (:meth:`SimulationPlant.step_switching`)."""

    def step_switching(self, u_held: float, u_new: float, switch_substeps: int) -> FloatArray:
        """Advance one period: ``u_held`` for ``switch_substeps`` sub-steps, then ``u_new``."""
        ...


class Reference(Protocol):
    """What the loop needs of a reference generator (``eh_reference.core``)."""

    def sample(self, t: float) -> ReferenceSample:
        """Reference and its derivatives at ``t`` [s]."""
        ...


class SensorReader(Protocol):
    """What the loop needs of a sensor model (:class:`eh_plant_sim.sensors.Sensors`)."""

    def read(
        self, period: int, x1: float, x2: float, x3: float, x4: float
    ) -> tuple[float, float, float, float]:
        """Readings of x1 [m], x2 [m/s], x3 [Pa], x4 [m] in control period ``period``."""
        ...


OpenLoopInput = Callable[[float], float]
"""An open-loop servovalve input u(t) [-] of time [s]."""


@dataclass(frozen=True)
class Trace:
    """A closed-loop (or open-loop) run, one row per control period (see :data:`CSV_COLUMNS`).

    ``saturated`` and ``fallback`` are the controller's per-period flags
    (the law hit the bound; the step fell back to the safe command); both
    False for an open-loop input.
    """

    t: FloatArray
    r: FloatArray
    r_d1: FloatArray
    r_d2: FloatArray
    r_d3: FloatArray
    r_d4: FloatArray
    x1: FloatArray
    x2: FloatArray
    x3: FloatArray
    x4: FloatArray
    x5: FloatArray
    u: FloatArray
    saturated: BoolArray
    fallback: BoolArray
    control_period: float

    def __len__(self) -> int:
        return int(self.t.size)

    def table(self) -> FloatArray:
        """The numeric columns as an (n, 12) array in :data:`CSV_COLUMNS` order."""
        return np.column_stack([getattr(self, name) for name in CSV_COLUMNS])

    def error(self) -> FloatArray:
        """Tracking error x1 - r [m]."""
        return self.x1 - self.r

    def to_csv(self, path: str | Path) -> None:
        """Write the trace as CSV with the header ``t,r,r_d1,...,x5,u`` (SI units)."""
        np.savetxt(
            Path(path), self.table(), fmt="%.12g", delimiter=",", header=",".join(CSV_COLUMNS), comments=""
        )


def _is_controller(obj: Controller | OpenLoopInput) -> bool:
    return hasattr(obj, "step") and hasattr(obj, "reset")


def run(
    plant: Plant,
    reference: Reference,
    controller_or_open_loop_input: Controller | OpenLoopInput,
    duration: float,
    progress: bool = True,
    sensors: SensorReader | None = None,
    piston_velocity: bool = True,
    delays: IntArray | None = None,
    reference_age: FloatArray | None = None,
    align_reference: bool = False,
    command_substep: int = 0,
    stalled: BoolArray | None = None,
) -> Trace:
    """Run the loop for ``duration`` [s] from the plant's current time and state.

    ``controller_or_open_loop_input`` is a controller (the
    :class:`eh_controller.core.base.Controller` protocol, stepped once per
    period) or a function u(t). The number of rows is round(duration / T).
    ``progress`` shows a tqdm bar on stderr when it is a terminal and the run
    has at least 10 000 periods. ``sensors`` turns the true x1..x4 into the
    controller's readings (None: exact); ``piston_velocity`` False gives the
    controller x2 = NaN (no velocity sensor: it estimates x2).

    ``delays[k]``: the whole periods the command of t_k takes to reach the plant (None: none);
    over each period the plant applies the newest command that has arrived (0 before the
    first), as :func:`simulate` does. ``reference_age[k]`` [s]: the controller gets the
    reference sampled that long before t_k (not before 0), moved to t_k
    (:meth:`ReferenceSample.at`) when ``align_reference``. The trace's ``u`` is the command
    computed at t_k; its reference is the one at t_k.

    ``command_substep`` > 0: the command reaches the plant that many of its sub-steps into
    the period, the previous one acting until then (the plant needs ``step_switching``).
    ``stalled[k]`` True: the controller does not run in period k and the previous command is
    held (the loop stalled), the trace's ``u`` that command.
    """
    period = plant.control_period
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be positive and finite, got {duration!r}")
    periods = round(duration / period)
    if periods < 1:
        raise ValueError(f"duration {duration:g} s is shorter than one control period {period:g} s")
    switching = cast(SwitchingPlant, plant)
    if command_substep and not hasattr(plant, "step_switching"):
        raise TypeError("command_substep needs a plant with step_switching")
    for name, option in (("delays", delays), ("reference_age", reference_age), ("stalled", stalled)):
        if option is not None and len(option) < periods:
            raise ValueError(f"{name} has {len(option)} values for {periods} periods")
    controller: Controller | None = None
    open_loop: OpenLoopInput | None = None
    if _is_controller(controller_or_open_loop_input):
        controller = cast(Controller, controller_or_open_loop_input)
    else:
        open_loop = cast(OpenLoopInput, controller_or_open_loop_input)
    rows: list[tuple[float, ...]] = []
    saturated = np.zeros(periods, dtype=bool)
    fallback = np.zeros(periods, dtype=bool)
    x = plant.state.tolist()
    five_states = len(x) == 5
    start = plant.time
    bar = _progress_bar(periods, progress)
    commands: list[float] = []
    applied = -1
    held = 0.0
    for k in range(periods):
        t = start + k * period
        ref = reference.sample(t)
        given = ref if reference_age is None else reference.sample(max(t - float(reference_age[k]), 0.0))
        if align_reference:
            given = given.at(t)
        if stalled is not None and stalled[k]:
            u = held
        elif controller is not None:
            m1, m2, m3, m4 = x[:4] if sensors is None else sensors.read(k, x[0], x[1], x[2], x[3])
            out = controller.step(Measurement(t, m1, m2 if piston_velocity else math.nan, m3, m4), given)
            u = out.u
            saturated[k] = out.saturated
            fallback[k] = not out.ok
        elif open_loop is not None:
            u = float(open_loop(t))
        rows.append(
            (t, ref.r, ref.r_d1, ref.r_d2, ref.r_d3, ref.r_d4, *x[:4], x[4] if five_states else math.nan, u)
        )
        if delays is not None:
            commands.append(u)
            newest = k
            while newest > applied and newest + int(delays[newest]) > k:
                newest -= 1
            applied = max(applied, newest)
            u = commands[applied] if applied >= 0 else 0.0
        x = (
            plant.step(u) if command_substep == 0 else switching.step_switching(held, u, command_substep)
        ).tolist()
        held = u
        if bar is not None and (k + 1) % _PROGRESS_CHUNK == 0:
            bar.update(_PROGRESS_CHUNK)
    if bar is not None:
        bar.close()
    table = np.asarray(rows, dtype=float)
    columns = {name: np.ascontiguousarray(table[:, i]) for i, name in enumerate(CSV_COLUMNS)}
    return Trace(**columns, saturated=saturated, fallback=fallback, control_period=period)


def _progress_bar(periods: int, progress: bool) -> _Bar | None:
    if not progress or periods < _PROGRESS_MIN_PERIODS or not sys.stderr.isatty():
        return None
    from tqdm import tqdm  # noqa: PLC0415 - only needed on a terminal

    bar: _Bar = tqdm(total=periods, unit="period", unit_scale=True, leave=False)
    return bar


class _Bar(Protocol):
    def update(self, n: int) -> object: ...

    def close(self) -> None: ...


__all__ = [
    "CSV_COLUMNS",
    "OpenLoopInput",
    "Plant",
    "Reference",
    "SensorReader",
    "SwitchingPlant",
    "Trace",
    "run",
]
