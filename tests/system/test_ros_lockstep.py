"""Lockstep through three real processes over DDS reproduces the offline closed loop, deterministically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eh_bag.metrics import tracking_metrics
from eh_bringup.bringup import RunOptions, log_metrics, run_stack
from eh_bringup.closed_loop import run
from eh_controller.core.registry import load_controller_config, make_controller
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml
from eh_plant_sim.core import SimulationPlant, load_simulation_config
from eh_reference.core import ReferenceConfig, make_reference

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DURATION = 3.0
KIND = "bcsm-hinf"


def _lockstep(run_dir: Path, domain: int) -> np.ndarray:
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=DURATION,
            record=False,
            controller=KIND,
            run_dir=run_dir,
            progress=False,
            domain_id=domain,
        )
    )
    assert result.completed, f"lockstep run did not complete; logs in {run_dir}"
    assert all(code == 0 for code in result.exit_codes.values()), result.exit_codes
    return np.genfromtxt(result.controller_log, delimiter=",", names=True)


def test_lockstep_matches_offline_loop_and_repeats_exactly(tmp_path: Path, ros_domain: int) -> None:
    first = _lockstep(tmp_path / "a", ros_domain)
    second = _lockstep(tmp_path / "b", ros_domain)
    periods = round(DURATION / 1e-3)
    assert len(first) == periods
    # Deterministic: the same configuration publishes the same commands, bit for bit.
    np.testing.assert_array_equal(first["u"], second["u"])
    assert first["ok"].all()

    plant = SimulationPlant(load_simulation_config())
    reference = make_reference(
        load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")), 0.0, 0.0
    )
    trace = run(plant, reference, make_controller(KIND), DURATION, progress=False)
    np.testing.assert_allclose(first["t"], trace.t, atol=1e-9)
    # Stamps carry nanoseconds, so r(t) may differ in the last bits; the loops agree to rounding.
    np.testing.assert_allclose(first["u"], trace.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(first["x1"], trace.x1, rtol=0, atol=1e-9)

    u_max = load_controller_config(KIND).u_max
    offline = tracking_metrics(trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=u_max)
    nodes = log_metrics(tmp_path / "a" / "controller.csv", u_max)
    for key in ("rms_error_m", "max_error_m", "u_peak", "control_variation"):
        assert nodes[key] == pytest.approx(offline[key], rel=1e-6), key
