"""Process tuning of the nodes: CPU affinity (``cpus``) of every thread, and its validation.

Real node processes: the affinity is read back from the kernel for every
thread (/proc/<pid>/task), DDS threads included.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from helpers import wait_until

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, NodeLaunch
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py.runtime.scheduling import parse_cpus

pytestmark = [pytest.mark.ros]


def test_parse_cpus_accepts_lists_and_ranges_and_rejects_the_rest() -> None:
    assert parse_cpus("") == set()
    assert parse_cpus("0") == {0}
    allowed = sorted(os.sched_getaffinity(0))
    assert parse_cpus(f"{allowed[0]}-{allowed[-1]}") == set(range(allowed[0], allowed[-1] + 1))
    assert parse_cpus(" 0 , 0-0 ") == {0}
    for bad, fragment in (
        ("x", "not a list"),
        ("3-1", "not a valid"),
        ("-1", "not a"),
        ("4096", "available"),
    ):
        with pytest.raises(ValueError, match=fragment):
            parse_cpus(bad)


def _affinities(pid: int) -> dict[int, set[int]]:
    out: dict[int, set[int]] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out[int(task.name)] = os.sched_getaffinity(int(task.name))
        except (ProcessLookupError, FileNotFoundError):
            continue
    return out


def test_cpus_pins_every_thread_of_a_node(ros_processes: ProcessGroup, tmp_path: Path) -> None:
    cpu = min(os.sched_getaffinity(0))
    params = write_params_file(
        tmp_path / "params.yaml", {REFERENCE.name: {"mode": "realtime", "cpus": str(cpu)}}
    )
    node = ros_processes.start(REFERENCE.name, ros_argv(REFERENCE.executable, [params]))
    assert wait_until(lambda: f"all threads on CPU {cpu}" in node.log_text(), 60.0), node.log_text()
    threads = _affinities(node.pid)
    assert len(threads) > 1, "expected the DDS threads besides the main thread"
    assert all(cpus == {cpu} for cpus in threads.values()), threads


@pytest.mark.parametrize(
    ("node", "params", "message"),
    [
        (CONTROLLER, {"cpus": "first"}, "controller_node: cpus: 'first' is not a list like '1' or '0,2-3'"),
        (REFERENCE, {"cpus": "0-"}, "reference_node: cpus: '0-' is not a list"),
        (SIMULATOR, {"load_scale": -1.0}, "plant_sim_node: Invalid parameter value (-1.0)"),
        (CONTROLLER, {"busy_tail_s": 0.001}, "Parameter busy_tail_s out of range"),
        (CONTROLLER, {"stale_timeout_s": "soon"}, "expecting type 'DOUBLE'"),
    ],
)
def test_invalid_start_parameters_stop_the_node_with_a_one_line_reason(
    node: NodeLaunch, params: dict[str, object], message: str, ros_processes: ProcessGroup, tmp_path: Path
) -> None:
    path = write_params_file(tmp_path / "params.yaml", {node.name: params})
    process = ros_processes.start(node.name, ros_argv(node.executable, [path]))
    assert wait_until(lambda: not process.running(), 60.0), f"{node.name} did not stop"
    assert process.popen.returncode == 2, process.log_text()
    log = process.log_text()
    assert message in log, log
    assert "Traceback" not in log, log
