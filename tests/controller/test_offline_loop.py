"""The offline loop: one row per period, zero-order hold, controller flags, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from eh_bringup.closed_loop import CSV_COLUMNS, Trace, run
from eh_controller.core.base import ControlOutput
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import DesignModelPlant, DisturbanceParameters, SimulationConfig, SimulationPlant


class Ramp:
    """A reference r = 0.01 t [m] with its derivatives."""

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(t, 0.01 * t, 0.01, 0.0, 0.0, 0.0)


class Proportional:
    """u = -gain (x1 - r), clipped at u_max: enough of a controller to close the loop."""

    def __init__(self, gain: float = 0.05, u_max: float = 1e-3) -> None:
        self.gain, self.u_max = gain, u_max
        self.measured: list[Measurement] = []

    @property
    def sample_time(self) -> float:
        return 1e-3

    def reset(self) -> None:
        self.measured.clear()

    def hold(self) -> None:
        pass

    def step(self, measurement: Measurement, reference: ReferenceSample) -> ControlOutput:
        self.measured.append(measurement)
        law = -self.gain * (measurement.piston_position - reference.r)
        clipped = max(-self.u_max, min(self.u_max, law))
        return ControlOutput(clipped, saturated=clipped != law)


QUIET = SimulationConfig(disturbance=DisturbanceParameters(load_enabled=False, friction_enabled=False))


def test_rows_are_states_before_the_held_input() -> None:
    controller = Proportional()
    trace = run(SimulationPlant(QUIET), Ramp(), controller, 0.5, progress=False)
    assert len(trace) == 500
    assert trace.table().shape == (500, len(CSV_COLUMNS))
    assert np.allclose(trace.t, np.arange(500) * 1e-3)
    replay = SimulationPlant(QUIET)
    for k in range(499):
        state = replay.step(float(trace.u[k]))
        row = [trace.x1[k + 1], trace.x2[k + 1], trace.x3[k + 1], trace.x4[k + 1], trace.x5[k + 1]]
        assert row == state.tolist()
    assert controller.measured[10].piston_position == trace.x1[10]
    assert controller.measured[10].stamp == trace.t[10]


def test_closed_loop_tracks_and_records_saturation() -> None:
    trace = run(SimulationPlant(QUIET), Ramp(), Proportional(), 1.0, progress=False)
    assert abs(trace.error()[-1]) < 2e-3
    assert not trace.fallback.any()
    tight = run(SimulationPlant(QUIET), Ramp(), Proportional(u_max=1e-6), 1.0, progress=False)
    assert tight.saturated[10:].all()  # the ramp error exceeds the bound after a few periods
    assert np.all(np.abs(tight.u) <= 1e-6)


def test_open_loop_input_and_design_model_plant() -> None:
    trace = run(DesignModelPlant(QUIET), Ramp(), lambda t: 1e-4 * t, 0.2, progress=False)
    assert np.allclose(trace.u, 1e-4 * trace.t)
    assert np.all(np.isnan(trace.x5))
    assert not trace.saturated.any()


def test_runs_are_deterministic_and_continue_from_the_plant_time() -> None:
    config = SimulationConfig()
    first = run(SimulationPlant(config), Ramp(), Proportional(), 0.3, progress=False)
    second = run(SimulationPlant(config), Ramp(), Proportional(), 0.3, progress=False)
    assert np.array_equal(first.table(), second.table())
    plant = SimulationPlant(config)
    run(plant, Ramp(), Proportional(), 0.1, progress=False)
    later: Trace = run(plant, Ramp(), Proportional(), 0.1, progress=False)
    assert later.t[0] == pytest.approx(0.1)


def test_bad_duration_is_rejected() -> None:
    with pytest.raises(ValueError, match="duration"):
        run(SimulationPlant(QUIET), Ramp(), Proportional(), 0.0, progress=False)
    with pytest.raises(ValueError, match="shorter than one control period"):
        run(SimulationPlant(QUIET), Ramp(), Proportional(), 1e-5, progress=False)
