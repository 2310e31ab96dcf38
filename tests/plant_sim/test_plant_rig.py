"""The simulator's per-period work without rclpy (eh_plant_sim.rig.SimulatedRig): the container's write,
the held command and its timeout, late periods, the plant's refusal."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from eh_plant_sim.core import EndStops, SimulationPlant, load_simulation_config
from eh_plant_sim.faults import PistonSensorFault, SensorFaultConfig
from eh_plant_sim.rig import SimulatedRig
from eh_plant_sim.sensors import SensorModel, Sensors


def _rig() -> SimulatedRig:
    return SimulatedRig(
        load_simulation_config(), EndStops(), Sensors(SensorModel()), PistonSensorFault(SensorFaultConfig())
    )


def test_the_rig_imports_no_rclpy() -> None:
    code = "import sys, eh_plant_sim.rig; assert 'rclpy' not in sys.modules, sorted(sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_write_steps_the_plant_as_the_core_does_bit_for_bit() -> None:
    rig = _rig()
    plant = SimulationPlant(load_simulation_config())
    for k, u in enumerate((0.004, None, -0.002, None, 0.001)):
        held = rig.u
        assert rig.write(u, 3, False, None) is None
        plant.step_switching(held, held if u is None else u, 3 if u is not None else 0)
        np.testing.assert_array_equal(rig.plant.state, plant.state)
        assert rig.steps == k + 1
        assert rig.now_ns() == (k + 1) * rig.period_ns
    # The ideal sensors read the state itself (the spool velocity too).
    x1, x2, x3, x4, x5 = rig.plant.state.tolist()
    assert rig.reading() == (x1, x2, x3, x4, x5)


def test_without_commands_the_valve_centres_after_the_timeout_and_late_periods_are_counted() -> None:
    rig = _rig()
    rig.write(0.004, 0, False, 10.0)
    rig.write(None, 0, True, 10.0)  # a late period within the timeout: the command holds
    assert (rig.u, rig.late_periods, rig.centred) == (0.004, 1, 0)
    rig.last_command_wall -= 11.0
    rig.write(None, 0, False, 10.0)
    assert (rig.u, rig.u_stamp_ns, rig.centred) == (0.0, -1, 1)
    # Lockstep (no timeout): the held command stays however long no command comes.
    rig.write(0.003, 0, False, None)
    rig.last_command_wall -= 1e6
    rig.write(None, 0, False, None)
    assert rig.u == 0.003


def test_a_refused_step_holds_the_valve_centred_and_is_reported() -> None:
    rig = _rig()
    before = rig.plant.state
    refusal = rig.write(float("nan"), 5, False, None)
    assert refusal is not None
    assert "finite" in refusal
    centred = SimulationPlant(load_simulation_config())
    centred.reset(before.tolist())
    centred.step(0.0)
    np.testing.assert_array_equal(rig.plant.state, centred.state)
    assert rig.steps == 1
