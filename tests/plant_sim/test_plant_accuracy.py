"""Step-halving accuracy of the plant integrator (issue 2: 2 s multisine response).

The input is a multisine valve command that moves the piston about +-40 mm
at up to 0.26 m/s (the reference's range), held over each 1 ms period.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from eh_plant_sim.core import DesignModelPlant, DisturbanceParameters, SimulationConfig, SimulationPlant

DURATION = 2.0
AMPLITUDE = 1e-3


def multisine(t: float) -> float:
    return AMPLITUDE * (
        math.sin(2 * math.pi * 1.3 * t)
        + 0.6 * math.sin(2 * math.pi * 3.7 * t + 1.0)
        + 0.3 * math.sin(2 * math.pi * 11.0 * t + 2.0)
    )


def response(plant: SimulationPlant | DesignModelPlant) -> npt.NDArray[np.float64]:
    periods = round(DURATION / plant.control_period)
    return np.array([plant.step(multisine(k * plant.control_period))[0] for k in range(periods)])


def config(substeps: int, disturbed: bool) -> SimulationConfig:
    disturbance = DisturbanceParameters(load_enabled=disturbed, friction_enabled=disturbed)
    return SimulationConfig(disturbance=disturbance, substeps=substeps)


def halving_change(plant_type: type[SimulationPlant] | type[DesignModelPlant], disturbed: bool) -> float:
    default = SimulationConfig().substeps
    coarse = response(plant_type(config(default, disturbed)))
    fine = response(plant_type(config(2 * default, disturbed)))
    assert np.ptp(fine) > 0.03, "the test input must move the piston over a realistic stroke"
    return float(np.max(np.abs(coarse - fine)) / np.max(np.abs(fine)))


@pytest.mark.parametrize("plant_type", [SimulationPlant, DesignModelPlant])
def test_smooth_plant_halving_the_step_changes_position_below_1e_6(
    plant_type: type[SimulationPlant] | type[DesignModelPlant],
) -> None:
    assert halving_change(plant_type, disturbed=False) < 1e-6


def test_disturbed_plant_halving_the_step_changes_position_below_1e_3() -> None:
    assert halving_change(SimulationPlant, disturbed=True) < 1e-3


def test_runs_are_deterministic() -> None:
    first = response(SimulationPlant(SimulationConfig()))
    second = response(SimulationPlant(SimulationConfig()))
    assert np.array_equal(first, second)
