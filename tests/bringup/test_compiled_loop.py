"""The closed-loop library (eh_controller.core.closed_loop): the compiled loop (simulate) against the
Python loop (run), and run's options for the benchmarks.

Every Monte Carlo and tuning benchmark runs the compiled loop; these tests hold it to the offline
loop that eh-sim runs, with exact readings, with a sensor model and no velocity sensor, and with a
command delay schedule; and run with a command landing mid-period and stalls to the loop written out.
"""

from __future__ import annotations

import numpy as np
import pytest

from eh_bringup.bench.delay import DelayProfile
from eh_bringup.closed_loop import (
    controller_arrays,
    nominal_loop,
    reference_table,
    run,
    simulate,
)
from eh_bringup.offline import sensor_overrides
from eh_controller.core.registry import make_controller
from eh_msgs_py.samples import Measurement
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


def test_python_loop_delay_schedule_matches_the_compiled_loop() -> None:
    config = load_simulation_config()
    references = reference_table(config, DURATION)
    delays = DelayProfile("mixed", (0.4, 0.3, 0.2, 0.1)).schedule(references.shape[0], seed=5)
    plant, reference = nominal_loop(config)
    trace = run(plant, reference, make_controller("bcsm-hinf"), DURATION, False, delays=delays)
    errors, commands, _ = simulate(*controller_arrays("bcsm-hinf"), config, references, delays)
    np.testing.assert_allclose(errors, trace.error(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(commands, trace.u, rtol=0, atol=1e-9 * np.max(np.abs(trace.u)))


def test_python_loop_with_a_late_command_and_stalls_is_the_written_out_loop() -> None:
    # The loop of the container's cycle: the command lands 3 sub-steps in, the loop stalls now and then.
    periods = round(DURATION / 1e-3)
    stalled = np.zeros(periods, dtype=bool)
    stalled[300:320] = stalled[900:905] = True
    plant, reference = nominal_loop()
    trace = run(
        plant, reference, make_controller("bcsm-hinf"), DURATION, False, command_substep=3, stalled=stalled
    )
    plant, reference = nominal_loop()
    law = make_controller("bcsm-hinf")
    errors, commands, u = np.empty(periods), np.empty(periods), 0.0
    for k in range(periods):
        t = k * 1e-3
        x = plant.state
        sample = reference.sample(t)
        errors[k] = float(x[0]) - sample.r
        new = u if stalled[k] else law.step(Measurement(t, x[0], x[1], x[2], x[3]), sample).u
        plant.step_switching(u, new, 3)
        commands[k] = u = new
    np.testing.assert_array_equal(trace.error(), errors)
    np.testing.assert_array_equal(trace.u, commands)
    assert trace.u[310] == trace.u[299]  # held while stalled


@pytest.mark.parametrize("align", [False, True])
def test_python_loop_with_an_old_reference_is_the_written_out_loop(align: bool) -> None:
    # The controller gets the reference sampled up to 1 ms before the measurement, moved to it if align.
    periods = round(DURATION / 1e-3)
    ages = np.random.default_rng(2).uniform(0.0, 1e-3, periods)
    plant, reference = nominal_loop()
    trace = run(
        plant,
        reference,
        make_controller("bcsm-hinf"),
        DURATION,
        False,
        reference_age=ages,
        align_reference=align,
    )
    plant, reference = nominal_loop()
    law = make_controller("bcsm-hinf")
    errors, commands = np.empty(periods), np.empty(periods)
    for k in range(periods):
        t = k * 1e-3
        x = plant.state
        sample = reference.sample(t)
        given = reference.sample(max(t - ages[k], 0.0))
        errors[k] = float(x[0]) - sample.r
        commands[k] = law.step(Measurement(t, x[0], x[1], x[2], x[3]), given.at(t) if align else given).u
        plant.step(commands[k])
    np.testing.assert_array_equal(trace.error(), errors)
    np.testing.assert_array_equal(trace.u, commands)
    np.testing.assert_array_equal(trace.r, [reference.sample(t).r for t in trace.t])  # the trace's: at t_k
