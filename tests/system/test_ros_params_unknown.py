"""An unknown parameter is an error: eh-bringup refuses it before it starts anything, the nodes at start.

rclpy ignores an override that a node never declares, so a typo would run
with the default without a word. Here the console scripts run as a user
runs them (subprocesses): exit status 2 and one line naming node and
parameter; eh-bringup starts no process (its run folder is never created,
so there are no node logs).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from eh_bringup import bringup
from eh_bringup.bringup.params import typed_like
from eh_bringup.node_parameters import check_run_parameters, declared_parameters
from eh_bringup.processes import ProcessGroup, executable, ros_argv, write_params_file
from eh_msgs_py.params import ParameterError, check_known_parameters

NODES = ("controller_node", "reference_node", "plant_sim_node", "recorder_node")
START_TIMEOUT_S = 120.0


# --- the shared rule -------------------------------------------------------------------------------


def test_declared_nested_and_standard_names_pass() -> None:
    check_known_parameters(
        "controller_node",
        ["limits.max_command", "use_sim_time", "qos_overrides./eh/servovalve_command.publisher.depth"],
        ["limits.max_command", "stale_timeout_s"],
    )


@pytest.mark.parametrize(
    ("given", "fragment"),
    [
        (["no_such"], "unknown parameter controller_node.no_such (not declared by controller_node)"),
        (["stale_timeout"], "controller_node.stale_timeout (not declared by controller_node; did you mean "),
        (["limits.max_foo", "x"], "unknown parameters controller_node.limits.max_foo, controller_node.x"),
        (["limits"], "controller_node.limits"),
    ],
)
def test_unknown_names_are_refused_naming_node_and_parameter(given: list[str], fragment: str) -> None:
    with pytest.raises(ParameterError) as err:
        check_known_parameters("controller_node", given, ["limits.max_command", "stale_timeout_s"])
    assert fragment in str(err.value)
    assert "\n" not in str(err.value)


def test_run_check_knows_nodes_sections_and_wildcards() -> None:
    known = {"a_node": frozenset({"x", "s.y"}), "b_node": frozenset({"x"})}
    nodes = ["a_node", "b_node"]
    check_run_parameters({"a_node": {"x": 1, "s": {"y": 2}}, "/eh/b_node": {"x": 0}}, nodes, known)
    check_run_parameters({"/**": {"x": 1, "use_sim_time": True}}, nodes, known)
    with pytest.raises(ParameterError, match=r"^c_node: unknown node; the loop's nodes are a_node, b_node$"):
        check_run_parameters({"c_node": {"x": 1}}, nodes, known)
    with pytest.raises(ParameterError, match=r"b_node\.s\.y"):
        check_run_parameters({"/**": {"s": {"y": 2}}}, nodes, known)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_the_shipped_presets_pass_the_check(mode: str) -> None:
    bringup.check_params(bringup.RunOptions(mode=mode))
    known = declared_parameters()
    assert set(NODES) <= set(known)
    assert {"stale_timeout_s", "limits.max_command", "log_path"} <= known["controller_node"]
    assert {"min_subscribers.joint_states", "duration_s"} <= known["plant_sim_node"]


# --- eh-bringup, as a user runs it -------------------------------------------------------------------


def _eh_bringup(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [executable("eh-bringup"), *args], cwd=cwd, capture_output=True, text=True, timeout=120, check=False
    )


def _preset_with(mode: str, node: str, extra: dict[str, Any]) -> dict[str, dict[str, Any]]:
    sections = bringup.load_params_file(bringup.preset_file(mode))
    sections[node].update(extra)
    return sections


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("param", "unknown parameter plant_sim_node.no_such (not declared by plant_sim_node)"),
        (
            "file-parameter",
            "unknown parameter controller_node.stale_timeout (not declared by controller_node",
        ),
        ("file-node", "controler_node: unknown node; the loop's nodes are "),
    ],
)
def test_eh_bringup_refuses_unknown_parameters_before_starting_anything(
    tmp_path: Path, case: str, expected: str
) -> None:
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    args = ["run", "--mode", "lockstep", "--duration", "1", "--run-dir", str(run_dir), "--bag", str(bag)]
    if case == "param":
        args += ["--param", "plant_sim_node.no_such=1"]
    elif case == "file-parameter":
        preset = _preset_with("lockstep", "controller_node", {"stale_timeout": 0.01})
        args += ["--params-file", str(write_params_file(tmp_path / "typo.yaml", preset))]
    else:
        preset = bringup.load_params_file(bringup.preset_file("lockstep"))
        preset["controler_node"] = preset.pop("controller_node")
        args += ["--params-file", str(write_params_file(tmp_path / "typo.yaml", preset))]
    proc = _eh_bringup(args, tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("eh-bringup: error: ")
    assert expected in lines[0]
    # Nothing started: no run folder (node logs, params.yaml), no bag.
    assert not run_dir.exists()
    assert not bag.exists()


@pytest.mark.parametrize(
    ("known", "given", "expected"),
    [
        ("", 0, "0"),  # cpus=0: the CPU list "0", not the integer
        (0.01, 1, 1.0),  # stale_timeout_s=1: one second
        (0.01, 0.5, 0.5),
        (50, 45, 45),
        ("events", "single", "single"),
        (True, False, False),
        ("", True, True),  # a bool stays a bool (rclpy then names the type error)
        (None, 3, 3),  # a parameter no preset lists: as given
    ],
)
def test_param_values_take_the_presets_type(known: Any, given: Any, expected: Any) -> None:
    value = typed_like(known, given)
    assert value == expected
    assert type(value) is type(expected)


def test_param_values_in_the_other_modes_type_reach_the_node(tmp_path: Path) -> None:
    """``cpus`` is only in realtime.yaml and ``stale_timeout_s`` is a float: a lockstep run with
    ``--param controller_node.cpus=0 --param controller_node.stale_timeout_s=1`` starts, and the
    controller has both (without the conversion rclpy refused the int and the container exited)."""
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    args = ["run", "--mode", "lockstep", "--duration", "1", "--run-dir", str(run_dir), "--bag", str(bag)]
    args += ["--quiet", "--param", "controller_node.cpus=0", "--param", "controller_node.stale_timeout_s=1"]
    proc = _eh_bringup(args, tmp_path)
    assert proc.returncode == 0, proc.stderr
    log = (run_dir / "container.log").read_text(encoding="utf-8")
    assert "stale_timeout=1 s" in log
    assert "all threads on CPU 0" in log
    assert "stale_timeout_s: 1.0" in (run_dir / "params.yaml").read_text(encoding="utf-8")


def test_a_node_that_fails_at_start_is_named_with_its_error(tmp_path: Path) -> None:
    """A value only the start can refuse (the law's synthesis, eq. (17), runs at configure: gamma1 below
    the attainable level) ends the container: eh-bringup fails (exit 1) with the controller's reason as
    the last line, removes the empty bag (nothing to report: no report is attempted) and keeps the
    node logs. A value the check before start can refuse never gets that far
    (tests/bringup/test_bringup_bad_input.py)."""
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    args = ["run", "--mode", "lockstep", "--duration", "1", "--run-dir", str(run_dir), "--bag", str(bag)]
    args += ["--quiet", "--overrides", "{block1.gamma1: 0.01}"]
    proc = _eh_bringup(args, tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert f"container exited early; see {run_dir}" in proc.stderr
    assert "exit codes: container=1" in proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("eh-bringup: error: container: controller: configure/activate failed: "), last
    assert "no stabilising solution for gamma = 0.01" in last
    assert "the attainable level is about 0.04167" in last
    # The recorder, built before the controller failed, closed its bag with nothing in it: removed,
    # and said so; no report attempted.
    assert f"bag {bag} removed: it holds no messages" in proc.stdout
    assert not bag.exists()
    assert "eh-bag report" not in proc.stdout + proc.stderr
    assert "no metrics" not in proc.stderr
    assert (run_dir / "container.log").is_file()


def test_an_existing_bag_folder_is_refused_before_starting_anything(tmp_path: Path) -> None:
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    bag.mkdir()
    args = ["run", "--mode", "lockstep", "--duration", "1", "--run-dir", str(run_dir), "--bag", str(bag)]
    proc = _eh_bringup(args, tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"eh-bringup: error: --bag {bag}: exists (a bag is never overwritten); choose a new folder"
    ]
    assert not run_dir.exists()
    assert not any(bag.iterdir())


def test_a_reused_run_folder_is_never_reported_from_the_earlier_run(tmp_path: Path) -> None:
    """A second run into the same --run-dir whose controller never starts fails without metrics: the
    first run's controller.csv, metrics.json and report are gone, not shown as this run's result."""
    run_dir = tmp_path / "run"
    first = ["run", "--mode", "lockstep", "--duration", "3", "--quiet", "--run-dir", str(run_dir)]
    proc = _eh_bringup([*first, "--no-record"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (run_dir / "controller.csv").exists()
    assert (run_dir / "metrics.json").exists()
    # The law's synthesis fails at configure (gamma1 below the attainable level, eq. (17)).
    proc = _eh_bringup([*first, "--no-record", "--overrides", "{block1.gamma1: 0.01}"], tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert (
        f"run folder {run_dir} reused: the earlier run's controller.csv, metrics.json removed" in proc.stdout
    )
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("eh-bringup: error: container: controller: configure/activate failed: "), last
    assert "tracking (controller log" not in proc.stdout
    assert not (run_dir / "controller.csv").exists()
    assert not (run_dir / "metrics.json").exists()


# --- the nodes, started as `ros2 run PKG EXE --ros-args --params-file F` -------------------------------


@pytest.mark.ros
@pytest.mark.parametrize("node", NODES)
def test_a_node_refuses_a_parameter_it_does_not_declare(
    node: str, ros_env: dict[str, str], tmp_path: Path
) -> None:
    bag = tmp_path / "bag"
    params: dict[str, dict[str, Any]] = {node: {"no_such_param": 1, "use_sim_time": False}}
    if node == "recorder_node":
        params[node]["output"] = str(bag)
    path = write_params_file(tmp_path / "params.yaml", params)
    proc = subprocess.run(
        ros_argv(node, [path]),
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT_S,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    mentions = [line for line in proc.stderr.splitlines() if "no_such_param" in line]
    assert mentions == [f"{node}: unknown parameter {node}.no_such_param (not declared by {node})"]
    assert not bag.exists(), "the recorder refuses before it creates its bag"


@pytest.mark.ros
def test_the_container_refuses_a_parameter_one_of_its_nodes_does_not_declare(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``ros2 run eh_bringup container --nodes ...``: the composed nodes check as they do alone."""
    path = write_params_file(tmp_path / "params.yaml", {"reference_node": {"no_such_param": 1}})
    argv = [
        executable("container"),
        "--nodes",
        "reference,controller",
        "--ros-args",
        "--params-file",
        str(path),
    ]
    proc = subprocess.run(
        argv, env=ros_env, capture_output=True, text=True, timeout=START_TIMEOUT_S, check=False
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    mentions = [line for line in proc.stderr.splitlines() if "no_such_param" in line]
    assert mentions == [
        "container: unknown parameter reference_node.no_such_param (not declared by reference_node)"
    ]


@pytest.mark.ros
def test_a_node_accepts_declared_nested_and_standard_parameters(
    ros_processes: ProcessGroup, tmp_path: Path
) -> None:
    """Lockstep simulator with nested and standard parameters: it passes the check and waits for peers."""
    params: dict[str, dict[str, Any]] = {
        "/**": {"use_sim_time": False},
        "plant_sim_node": {
            "mode": "lockstep",
            "min_subscribers": {"joint_states": 2, "clock": 1},
            "qos_overrides": {"/clock": {"publisher": {"depth": 10}}},
            "startup_timeout_s": 60.0,
        },
    }
    path = write_params_file(tmp_path / "params.yaml", params)
    process = ros_processes.start("plant_sim_node", ros_argv("plant_sim_node", [path]))
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline and "waiting for subscribers" not in process.log_text():
        assert process.running(), process.log_text()
        time.sleep(0.2)
    assert "waiting for subscribers" in process.log_text()
    assert process.running()
    assert "unknown parameter" not in process.log_text()


@pytest.mark.ros
@pytest.mark.slow
def test_the_schema_lists_what_the_nodes_declare() -> None:
    """config/node_parameters.yaml is up to date (else: python -m eh_bringup.node_parameters --write)."""
    proc = subprocess.run(
        [sys.executable, "-m", "eh_bringup.node_parameters", "--check"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
