"""The compiled closed loop (eh_controller.core.closed_loop.simulate) against the Python loop (run).

Every Monte Carlo and tuning benchmark runs the compiled loop; these tests hold it to the offline
loop that eh-sim runs, with exact readings and with a sensor model and no velocity sensor.
"""

from __future__ import annotations

import numpy as np
import pytest

from eh_bringup.closed_loop import (
    controller_arrays,
    nominal_loop,
    reference_table,
    run,
    simulate,
)
from eh_bringup.offline import sensor_overrides
from eh_controller.core.registry import make_controller
from eh_plant_sim.core.parameters import load_simulation_config
from eh_plant_sim.sensors import Sensors, load_sensor_model

DURATION = 1.5


@pytest.mark.parametrize(("kind", "preset"), [("bcsm-hinf", None), ("pid", None), ("bcsm-hinf", "driver")])
def test_compiled_loop_matches_the_python_loop(kind: str, preset: str | None) -> None:
    config = load_simulation_config()
    plant, reference = nominal_loop(config)
    trace = run(plant, reference, make_controller(kind, preset), DURATION, progress=False)
    errors, commands, done = simulate(
        *controller_arrays(kind, preset), config, reference_table(config, DURATION)
    )
    assert done == len(trace)
    np.testing.assert_allclose(errors, trace.error(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(commands, trace.u, rtol=0, atol=1e-9 * np.max(np.abs(trace.u)))


@pytest.mark.parametrize("kind", ["bcsm-hinf", "pid"])
def test_compiled_loop_reads_the_sensor_model_without_velocity(kind: str) -> None:
    config = load_simulation_config()
    rig = load_sensor_model("rig")
    overrides = sensor_overrides(kind, rig, {})
    plant, reference = nominal_loop(config)
    controller = make_controller(kind, None, overrides)
    trace = run(plant, reference, controller, DURATION, False, Sensors(rig), False)
    errors, commands, done = simulate(
        *controller_arrays(kind, None, overrides),
        config,
        reference_table(config, DURATION),
        sensors=rig,
        piston_velocity=False,
    )
    assert done == len(trace)
    np.testing.assert_allclose(errors, trace.error(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(commands, trace.u, rtol=0, atol=1e-9 * np.max(np.abs(trace.u)))
    # The readings matter: the exact-reading run differs.
    exact, _, _ = simulate(
        *controller_arrays(kind, None, overrides), config, reference_table(config, DURATION)
    )
    assert np.max(np.abs(exact - errors)) > 1e-7
