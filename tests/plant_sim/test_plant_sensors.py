"""The simulator's sensor model: presets, seeded reproducibility, noise statistics, quantisation, eh-sim."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from eh_bringup.offline import main as eh_sim
from eh_msgs_py.params import ParameterError
from eh_plant_sim.sensors import (
    SENSOR_PRESETS,
    SensorModel,
    Sensors,
    load_sensor_model,
    noise_table,
    quantisation_steps,
    quantise,
)

TRUE = (0.0123, -0.0456, 2.345e6, 1.5e-3)


def _readings(model: SensorModel, periods: int, state: tuple[float, ...] = TRUE) -> np.ndarray:
    sensors = Sensors(model)
    return np.array([sensors.read(k, *state) for k in range(periods)])


def test_presets_load_and_ideal_is_exact() -> None:
    models = {name: load_sensor_model(name) for name in SENSOR_PRESETS}
    assert models["ideal"] == SensorModel()
    assert Sensors(models["ideal"]).ideal
    assert Sensors(models["ideal"]).read(0, *TRUE) == TRUE
    # The rig is noisier than ideal and quieter than poor in every channel with noise.
    rig, poor = models["rig"], models["poor"]
    for field in ("piston_position_noise", "load_pressure_noise", "spool_position_noise"):
        assert 0.0 < getattr(rig, field) < getattr(poor, field), field
    assert load_sensor_model(Path(__file__).parents[2] / "src/eh_plant_sim/config/sensors_rig.yaml") == rig
    with pytest.raises(ParameterError, match="neither a preset"):
        load_sensor_model("shiny")


def test_seeded_readings_repeat_and_a_period_is_read_once() -> None:
    rig = load_sensor_model("rig")
    first = _readings(rig, 500)
    np.testing.assert_array_equal(first, _readings(rig, 500))
    other = _readings(dataclasses.replace(rig, seed=rig.seed + 1), 500)
    assert not np.array_equal(first[:, 0], other[:, 0])
    sensors = Sensors(rig)
    a = sensors.read(0, *TRUE)
    # A re-sent sample of the same period (lockstep) carries the same readings; the next one is new.
    assert sensors.read(0, *TRUE) == a
    assert sensors.read(1, *TRUE) != a
    np.testing.assert_array_equal(np.array(a), first[0])


def test_noise_has_the_configured_mean_and_standard_deviation() -> None:
    std = (2e-5, 5e-3, 4e4, 3e-5)
    model = SensorModel(
        piston_position_noise=std[0],
        piston_velocity_noise=std[1],
        load_pressure_noise=std[2],
        spool_position_noise=std[3],
        seed=7,
    )
    n = 40_000
    errors = _readings(model, n) - np.array(TRUE)
    for i in range(4):
        # Mean within 5 standard errors, std within 3 % (its standard error is 0.35 % here).
        assert abs(errors[:, i].mean()) < 5 * std[i] / math.sqrt(n), i
        assert errors[:, i].std() == pytest.approx(std[i], rel=0.03), i
    # The four channels are independent draws.
    correlation = np.corrcoef(errors.T)
    assert np.all(np.abs(correlation[np.triu_indices(4, 1)]) < 0.03)


def test_quantisation_rounds_to_the_grid() -> None:
    steps = (2e-6, 1e-3, 400.0, 1e-5)
    model = SensorModel(
        piston_position_step=steps[0],
        piston_velocity_step=steps[1],
        load_pressure_step=steps[2],
        spool_position_step=steps[3],
    )
    sensors = Sensors(model)
    states = np.random.default_rng(3).uniform(-1.0, 1.0, (2000, 4)) * np.array([0.2, 0.5, 5e6, 0.01])
    for k, state in enumerate(states):
        reading = np.array(sensors.read(k, *state))
        grid = reading / np.array(steps)
        np.testing.assert_allclose(grid, np.round(grid), atol=1e-6)
        assert np.all(np.abs(reading - state) <= np.array(steps) / 2 * (1 + 1e-9))
    # Noise then quantisation: readings on the grid, error std ~ sqrt(noise^2 + step^2 / 12).
    rig = load_sensor_model("rig")
    readings = _readings(rig, 20_000)
    pressure = readings[:, 2]
    np.testing.assert_allclose(pressure / rig.load_pressure_step, np.round(pressure / rig.load_pressure_step))
    assert np.std(pressure - TRUE[2]) == pytest.approx(math.sqrt(rig.load_pressure_variance), rel=0.03)


def test_noise_table_and_quantise_reproduce_the_readings() -> None:
    # What the compiled Monte Carlo loop applies (bench.sensors) is the sensor model itself.
    rig = load_sensor_model("rig")
    periods = 3000
    table = noise_table(rig, periods)
    steps = quantisation_steps(rig)
    sensors = Sensors(rig)
    for k in range(periods):
        expected = [quantise(TRUE[i] + table[k, i], steps[i]) for i in range(4)]
        assert sensors.read(k, *TRUE) == tuple(expected)


def test_eh_sim_with_rig_sensors_and_no_velocity_sensor(tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    status = eh_sim(
        ["--duration", "6", "--sensors", "rig", "--no-velocity-sensor", "--quiet", "--json", str(out)]
    )
    assert status == 0
    document = json.loads(out.read_text())
    assert document["sensors"] == "rig"
    assert document["piston_velocity_sensor"] is False
    # The estimated x2 and noisy readings still track (issue 15 goal on 20 s: RMS <= 0.1 mm).
    assert document["metrics"]["rms_error_m"] < 1e-4
    assert eh_sim(["--duration", "1", "--sensors", "nope", "--quiet"]) == 2
