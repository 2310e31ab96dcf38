"""Lockstep through the nodes with the rig and the poor sensor presets, no velocity sensor: the offline
commands, tracking."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from eh_bringup.bringup import RunOptions, log_metrics, run_stack
from eh_bringup.closed_loop import run
from eh_bringup.offline import sensor_overrides
from eh_controller.core.registry import load_controller_config, make_controller
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml
from eh_plant_sim.core import SimulationPlant, load_simulation_config
from eh_plant_sim.sensors import Sensors, load_sensor_model
from eh_reference.core import ReferenceConfig, make_reference

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DURATION = 3.0
KIND = "bcsm-hinf"


# RMS bound per sensor preset, about 3x the figure through the nodes (printed; 2026-12-21: rig 0.039 mm,
# the README's 0.038 mm offline; poor 0.043 mm, 0.042 mm offline).
PRESETS = [("rig", 1e-4), ("poor", 1.3e-4)]


@pytest.mark.parametrize(("preset", "bound"), PRESETS, ids=[p[0] for p in PRESETS])
def test_lockstep_with_rig_sensors_and_no_velocity_sensor(
    tmp_path: Path, ros_domain: int, preset: str, bound: float
) -> None:
    rig = load_sensor_model(preset)
    overrides = sensor_overrides(KIND, rig, {})
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=DURATION,
            record=False,
            controller=KIND,
            overrides=yaml.safe_dump(overrides, default_flow_style=True).strip(),
            run_dir=tmp_path,
            progress=False,
            domain_id=ros_domain,
            node_params={"plant_sim_node": {"sensors_preset": preset, "publish_piston_velocity": False}},
        )
    )
    assert result.completed, f"lockstep run did not complete; logs in {tmp_path}"
    assert all(code == 0 for code in result.exit_codes.values()), result.exit_codes
    log = np.genfromtxt(result.controller_log, delimiter=",", names=True)
    assert len(log) == round(DURATION / 1e-3)
    assert log["ok"].all()
    # The controller received no velocity (empty JointState velocity): the core estimated x2.
    assert np.isnan(log["x2"]).all()

    plant = SimulationPlant(load_simulation_config())
    reference = make_reference(
        load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")), 0.0, 0.0
    )
    controller = make_controller(KIND, None, overrides)
    trace = run(plant, reference, controller, DURATION, False, Sensors(rig), piston_velocity=False)
    # One sensor model, one reading per period, seeded: the nodes' commands are the offline ones.
    np.testing.assert_allclose(log["u"], trace.u, rtol=0, atol=1e-9)
    # The readings the controller logged are on the rig's grids and within a few std of the truth.
    assert np.max(np.abs(log["x1"] - trace.x1)) < 6 * rig.piston_position_noise + rig.piston_position_step
    metrics = log_metrics(result.controller_log, load_controller_config(KIND).u_max)
    offline = float(np.sqrt(np.mean((trace.x1 - trace.r)[round(2.0 / 1e-3) :] ** 2)))
    nodes = metrics["rms_error_m"]
    print(f"{preset}: rms {nodes * 1e3:.4f} mm through the nodes, {offline * 1e3:.4f} mm offline")
    assert metrics["rms_error_m"] < bound
    assert math.isfinite(metrics["control_variation"])
