"""/diagnostics statuses named the diagnostic_updater way, with a hardware_id, and older bags still read."""

from __future__ import annotations

from pathlib import Path

import pytest

from eh_bag.bagread import load_run
from eh_msgs_py import diagnostics as diag

REFERENCE_BAG = Path(__file__).resolve().parents[2] / "bags" / "reference"


def test_status_names_are_node_colon_task() -> None:
    assert diag.status_name("controller_node", diag.CONTROLLER_TASK) == "controller_node: Control Loop"
    assert diag.CONTROLLER_STATUS == "controller_node: Control Loop"
    assert diag.PLANT_STATUS == "plant_sim_node: Plant Simulation"
    assert diag.REFERENCE_STATUS == "reference_node: Reference"
    for task in (diag.CONTROLLER_TASK, diag.PLANT_TASK, diag.REFERENCE_TASK):
        assert task[0].isupper(), "short capitalised task names"
        assert "node" not in task.lower(), "the node's name is the prefix, not part of the task"


def test_hardware_id_is_none_by_default_and_never_empty() -> None:
    status = diag.make_status(diag.CONTROLLER_STATUS, diag.OK, "running", {"ticks": 3})
    assert status.hardware_id == "none"
    (parsed,) = diag.parse_diagnostics(diag.make_array(1.0, [status]))
    assert (parsed.name, parsed.hardware_id, parsed.values["ticks"]) == (diag.CONTROLLER_STATUS, "none", "3")
    sim = diag.make_status(diag.PLANT_STATUS, diag.OK, "running", {}, hardware_id=diag.PLANT_HARDWARE_ID)
    assert sim.hardware_id == "eh_plant_sim"
    with pytest.raises(ValueError, match="hardware_id"):
        diag.make_status(diag.PLANT_STATUS, diag.OK, "running", {}, hardware_id="")


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("eh_controller", diag.CONTROLLER_STATUS),
        ("eh_plant_sim", diag.PLANT_STATUS),
        ("eh_reference", diag.REFERENCE_STATUS),
        ("rig_driver: Hardware", "rig_driver: Hardware"),
    ],
)
def test_statuses_of_older_bags_read_under_the_new_names(old: str, new: str) -> None:
    status = diag.make_status(old, diag.WARN, "x", {})
    (parsed,) = diag.parse_diagnostics(diag.make_array(0.0, [status]))
    assert parsed.name == new


def test_the_committed_reference_bag_still_reads_its_controller_status() -> None:
    run = load_run(REFERENCE_BAG, progress=False)
    names = {record.report.name for record in run.diagnostics}
    assert {diag.CONTROLLER_STATUS, diag.PLANT_STATUS, diag.REFERENCE_STATUS} <= names
    assert len(run.controller_status()) > 10
    assert run.latest_value(diag.KEY_MODE) == "lockstep"


@pytest.mark.parametrize(
    ("node", "namespace", "expected"),
    [
        ("/loop_a/controller_node", "/loop_a", True),
        ("/loop_b/controller_node", "/loop_a", False),
        ("/loop_a/sub/controller_node", "/loop_a", False),
        ("/eh/controller_node", "/eh", True),
        ("/controller_node", "", True),
        ("/controller_node", "/eh", False),
        (None, "/loop_a", True),
    ],
)
def test_a_status_is_read_in_the_namespace_of_the_node_that_reported_it(
    node: str | None, namespace: str, expected: bool
) -> None:
    """Loops side by side share /diagnostics and the status names: the reporting node's full name tells
    them apart (a status without it, from an older bag, is taken as the reader's)."""
    values = {} if node is None else {diag.KEY_NODE: node}
    (parsed,) = diag.parse_diagnostics(
        diag.make_array(0.0, [diag.make_status(diag.CONTROLLER_STATUS, 0, "", values)])
    )
    assert diag.in_namespace(parsed, namespace) is expected
