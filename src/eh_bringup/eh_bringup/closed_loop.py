"""The offline closed loop, :mod:`eh_controller.core.closed_loop` (re-exported for existing callers),
and its compiled twin on the simulation plant (:func:`simulate`), which the benchmarks and the tests
share.

eh_bag's replay needs the Python loop too, and eh_bringup depends on eh_bag: with the loop in
eh_bringup the two packages imported each other. The compiled loop needs the simulator's kernels,
which the controller core does not depend on, so it lives here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from eh_controller.core.closed_loop import (
    CSV_COLUMNS,
    OpenLoopInput,
    Plant,
    Reference,
    SensorReader,
    Trace,
    run,
)
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.core.plant import SimulationPlant

if TYPE_CHECKING:
    from eh_plant_sim.sensors import SensorModel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

EVALUATION_START = 2.0
"""Errors are measured for t >= 2 s (after the engagement blend), as in eh-sim."""


def default_reference(start_position: float, start_time: float) -> Reference:
    """The default Chen reference (reference.yaml) engaged at ``start_position`` [m], ``start_time`` [s]."""
    from eh_msgs_py.config import config_file  # noqa: PLC0415 - keep the module import light
    from eh_msgs_py.params import load_yaml  # noqa: PLC0415
    from eh_reference.core import ReferenceConfig, make_reference  # noqa: PLC0415

    reference_config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    return make_reference(reference_config, start_position=start_position, start_time=start_time)


def nominal_loop(config: SimulationConfig | None = None) -> tuple[SimulationPlant, Reference]:
    """The plant of ``config`` (None: simulation.yaml) and the default reference engaged at its start."""
    plant = SimulationPlant(load_simulation_config() if config is None else config)
    return plant, default_reference(float(plant.state[0]), plant.time)


def reference_table(config: SimulationConfig, duration: float) -> FloatArray:
    """The default Chen reference, engaged at ``config``'s start at t = 0, as an (n, 6) table
    t, r, r_d1..r_d4 for :func:`simulate`."""
    reference = default_reference(config.initial_state[0], 0.0)
    periods = round(duration / config.control_period)
    table = np.empty((periods, 6))
    for k in range(periods):
        t = k * config.control_period
        sample = reference.sample(t)
        table[k] = (t, sample.r, sample.r_d1, sample.r_d2, sample.r_d3, sample.r_d4)
    return table


def controller_arrays(
    kind: str, preset: str | None = None, overrides: dict[str, Any] | None = None
) -> tuple[int, FloatArray, int]:
    """(law id, packed constants, state size) of a registry controller, for :func:`simulate`."""
    from eh_bringup._closed_loop_kernel import LAW_BCSM, LAW_BCSM_DELAY, LAW_PID  # noqa: PLC0415 - numba
    from eh_controller.core import _kernels as law  # noqa: PLC0415
    from eh_controller.core import delay as delay_law  # noqa: PLC0415
    from eh_controller.core.registry import make_controller  # noqa: PLC0415 - scipy only here

    controller: Any = make_controller(kind, preset, overrides)
    if kind == "pid":
        return LAW_PID, controller.constants, law.T_SIZE
    if controller.config.delay.periods > 0:
        return LAW_BCSM_DELAY, controller.constants, delay_law.E_SIZE
    return LAW_BCSM, controller.constants, law.S_SIZE


def simulate(
    law_id: int,
    constants: FloatArray,
    state_size: int,
    config: SimulationConfig,
    references: FloatArray,
    delays: IntArray | None = None,
    sensors: SensorModel | None = None,
    piston_velocity: bool = True,
) -> tuple[FloatArray, FloatArray, int]:
    """One compiled closed loop on ``config``'s simulation plant (no end stops) from its initial state:
    (errors x1 - r [m], commands, periods done).

    ``references``: :func:`reference_table`. ``delays``: per period, how many periods late its
    command reaches the plant (None: none; the plant applies the newest command that has arrived).
    ``sensors``: the law reads that sensor model (:func:`eh_plant_sim.sensors.noise_table`, the
    simulator's own draws; None: the true state). ``piston_velocity`` False: the law gets x2 = NaN.
    A run whose error exceeds 1 m or whose state leaves the finite range stops: periods done < n.
    It reproduces :func:`run` with the same options to rounding (tests/bringup/test_compiled_loop.py).
    """
    from eh_bringup._closed_loop_kernel import LAW_BCSM, LAW_BCSM_DELAY, closed_loop  # noqa: PLC0415 - numba
    from eh_controller.core import _kernels as law  # noqa: PLC0415
    from eh_plant_sim.core.plant import disturbance_array, plant_array  # noqa: PLC0415
    from eh_plant_sim.sensors import noise_table, quantisation_steps  # noqa: PLC0415

    state = np.zeros(state_size)
    if law_id in (LAW_BCSM, LAW_BCSM_DELAY):
        state[law.S_SPOOL] = math.nan
        state[law.S_LAST_X3] = math.nan
    x = np.asarray(config.initial_state, dtype=float).copy()
    memory = np.array([x[1], 0.0])
    n = references.shape[0]
    errors = np.full(n, np.nan)
    commands = np.full(n, np.nan)
    late = np.zeros(n, dtype=np.int64) if delays is None else np.asarray(delays, dtype=np.int64)
    if late.shape != (n,) or (late < 0).any():
        raise ValueError(f"delays must be {n} non-negative whole periods")
    noise, steps = (
        (np.zeros((0, 4)), np.zeros(4))
        if sensors is None
        else (noise_table(sensors, n), quantisation_steps(sensors))
    )
    done: int = closed_loop(
        law_id,
        constants,
        state,
        x,
        memory,
        plant_array(config.plant),
        disturbance_array(config.disturbance),
        config.substeps,
        config.substep,
        config.substeps_per_friction_sample,
        False,
        references,
        noise,
        steps,
        piston_velocity,
        errors,
        commands,
        late,
    )
    return errors, commands, int(done)


def rms_after(errors: FloatArray, done: int, period: float, start: float = EVALUATION_START) -> float:
    """RMS of the error for t >= start [m]; inf when the run diverged (done < len(errors))."""
    if done < errors.shape[0]:
        return math.inf
    window = errors[round(start / period) :]
    return float(np.sqrt(np.mean(window**2)))


def control_variation(
    commands: FloatArray, done: int, period: float, start: float = EVALUATION_START
) -> float:
    """Mean |u[k] - u[k-1]| per second for t >= start [1/s] (eh-sim's chattering measure); inf if diverged."""
    if done < commands.shape[0]:
        return math.inf
    window = commands[round(start / period) :]
    return float(np.mean(np.abs(np.diff(window)))) / period


__all__ = [
    "CSV_COLUMNS",
    "EVALUATION_START",
    "OpenLoopInput",
    "Plant",
    "Reference",
    "SensorReader",
    "Trace",
    "control_variation",
    "controller_arrays",
    "default_reference",
    "nominal_loop",
    "reference_table",
    "rms_after",
    "run",
    "simulate",
]
