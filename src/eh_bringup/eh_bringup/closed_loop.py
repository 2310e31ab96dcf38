"""The offline closed loop, now :mod:`eh_controller.core.closed_loop` (re-exported for existing callers),
and its compiled form bound to the simulation plant (:func:`simulate`), which the benchmarks and the
tests share.

eh_bag's replay needs the loop too, and eh_bringup depends on eh_bag: with
the loop in eh_bringup the two packages imported each other.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from eh_controller.core import closed_loop as core
from eh_controller.core.closed_loop import (
    CSV_COLUMNS,
    EVALUATION_START,
    CompiledPlant,
    FloatArray,
    IntArray,
    OpenLoopInput,
    Plant,
    Reference,
    SensorReader,
    Trace,
    control_variation,
    controller_arrays,
    rms_after,
    run,
)
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.core.plant import SimulationPlant

if TYPE_CHECKING:
    from eh_plant_sim.sensors import SensorModel


def compiled_plant(config: SimulationConfig) -> CompiledPlant:
    """The simulation plant of ``config`` (no end stops) for the compiled loop."""
    from eh_plant_sim.core import _kernels  # noqa: PLC0415 - numba only here
    from eh_plant_sim.core.plant import disturbance_array, plant_array  # noqa: PLC0415
    from eh_plant_sim.sensors import quantise  # noqa: PLC0415

    return CompiledPlant(
        advance=_kernels.advance,
        quantise=quantise,
        parameters=plant_array(config.plant),
        disturbance=disturbance_array(config.disturbance),
        substeps=config.substeps,
        substep=config.substep,
        substeps_per_sample=config.substeps_per_friction_sample,
        control_period=config.control_period,
        initial_state=np.asarray(config.initial_state, dtype=float),
    )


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
    """The default Chen reference, engaged at ``config``'s start at t = 0, as an (n, 6) table."""
    reference = default_reference(config.initial_state[0], 0.0)
    periods = round(duration / config.control_period)
    return core.sample_table(reference, periods, config.control_period)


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
    """:func:`eh_controller.core.closed_loop.simulate` on ``config``'s simulation plant.

    ``sensors``: the readings of that sensor model (:func:`eh_plant_sim.sensors.noise_table`, the
    simulator's own draws; None: exact).
    """
    readings = None
    if sensors is not None:
        from eh_plant_sim.sensors import noise_table, quantisation_steps  # noqa: PLC0415

        readings = (noise_table(sensors, references.shape[0]), quantisation_steps(sensors))
    return core.simulate(
        law_id,
        constants,
        state_size,
        compiled_plant(config),
        references,
        delays,
        readings,
        piston_velocity,
    )


__all__ = [
    "CSV_COLUMNS",
    "EVALUATION_START",
    "OpenLoopInput",
    "Plant",
    "Reference",
    "SensorReader",
    "Trace",
    "compiled_plant",
    "control_variation",
    "controller_arrays",
    "default_reference",
    "nominal_loop",
    "reference_table",
    "rms_after",
    "run",
    "simulate",
]
