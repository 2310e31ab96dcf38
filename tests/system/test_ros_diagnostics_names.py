"""The running nodes name their /diagnostics statuses `<node name>: <Task>` and set hardware_id."""

from __future__ import annotations

from pathlib import Path

import pytest

from eh_bringup.bringup import RunOptions, run_stack
from eh_msgs_py import diagnostics as diag

pytestmark = pytest.mark.ros


def test_a_lockstep_run_reports_diagnostic_updater_names_and_hardware_ids(
    tmp_path: Path, ros_domain: int
) -> None:
    result = run_stack(
        RunOptions(
            mode="lockstep",
            # Long enough that the bringup's monitor has matched the nodes before the end even when
            # Fast DDS's first discovery announcements were missed (the next come 3 s later); the
            # container then flushes each node's last report (HostedNode.final_report).
            duration=5.0,
            record=False,
            run_dir=tmp_path / "run",
            progress=False,
            domain_id=ros_domain,
        )
    )
    assert result.completed, f"lockstep run did not complete; logs in {tmp_path / 'run'}"
    hardware = {name: status.hardware_id for name, status in result.statuses.items()}
    assert hardware == {
        "controller_node: Control Loop": "none",
        "reference_node: Reference": "none",
        "plant_sim_node: Plant Simulation": "eh_plant_sim",
    }
    assert result.controller_history, "the controller's statuses reached the bringup"
    assert all(s.name == diag.CONTROLLER_STATUS for s in result.controller_history)
    ticks = result.statuses[diag.CONTROLLER_STATUS].number(diag.KEY_TICKS_TOTAL)
    assert ticks is not None
    assert 0 < ticks <= 5001, "the status carries the loop statistics as before"
