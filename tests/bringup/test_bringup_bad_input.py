"""Bad input: one line naming the option, the value and what is accepted, exit 2, nothing left behind.

eh-bringup checks every value of a run before it starts anything, against the
nodes' own declarations and checks (eh_bringup.run_check); the nodes and the
container started alone (``ros2 run``) refuse a bad ``-p`` value the same way.
Each case runs the installed console script as a user does, in a fresh working
directory: nothing may appear under bags/ or out/runs/ (nor anywhere in it).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
import yaml

from eh_bringup import bringup
from eh_bringup.processes import executable, write_params_file
from eh_bringup.run_check import NODE_CHECKS

TIMEOUT_S = 120.0

# (arguments of `eh-bringup run`, what the one line must contain: the option with its value, what is accepted)
CASES = {
    "urdf": (["--urdf", "/nope.urdf"], ["--urdf /nope.urdf: cannot read"]),
    "ros2-control": (
        ["--mode", "realtime", "--no-sim", "--ros2-control", "/nope.yaml"],
        ["--ros2-control /nope.yaml: cannot read"],
    ),
    "reference": (
        ["--reference", "nosuch"],
        [
            "--reference nosuch: ",
            "reference_node.kind: 'nosuch' is not accepted",
            "accepted one of '', chen, hold, step, sine, multisine, excitation",
        ],
    ),
    "controller": (
        ["--controller", "nosuch"],
        [
            "--controller nosuch: ",
            "controller_node.controller_kind",
            "accepted one of bcsm-hinf, bcsm-ref13, pid",
        ],
    ),
    "overrides-yaml": (
        ["--overrides", "{u_max:"],
        ["--overrides '{u_max:': ", "controller_overrides: invalid YAML", "accepted a YAML mapping"],
    ),
    "overrides-value": (
        ["--overrides", "{u_max: -1}"],
        ["--overrides '{u_max: -1}': ", "u_max", "accepted (0, inf)"],
    ),
    "preset": (
        ["--preset", "nosuch"],
        ["--preset nosuch: ", "no preset 'nosuch'", "accepted one of tuned, paper, realtime, driver"],
    ),
    "param-range": (
        ["--param", "controller_node.stale_timeout_s=-1"],
        [
            "--param controller_node.stale_timeout_s=-1: ",
            "-1.0 is out of range",
            "accepted a number in [0.0001, 1]",
        ],
    ),
    "param-int-range": (
        ["--param", "controller_node.fifo_priority=150"],
        [
            "--param controller_node.fifo_priority=150: ",
            "150 is out of range",
            "accepted an integer in [0, 99]",
        ],
    ),
    "param-type": (
        ["--param", "controller_node.stale_timeout_s=fast"],
        ["--param controller_node.stale_timeout_s=fast: ", "'fast' is not a number", "accepted a number in"],
    ),
    "param-choice": (
        ["--param", "controller_node.timing=later"],
        [
            "--param controller_node.timing=later: ",
            "'later' is not accepted",
            "accepted one of timer, loop, sensor",
        ],
    ),
    "param-sensors": (
        ["--param", "plant_sim_node.sensors_preset=nosuch"],
        [
            "--param plant_sim_node.sensors_preset=nosuch: ",
            "plant_sim_node.sensors_preset: ",
            "ideal, rig, poor",
        ],
    ),
    "param-reference-file": (
        ["--param", "reference_node.config_file=/nope.yaml"],
        ["--param reference_node.config_file=/nope.yaml: ", "/nope.yaml: cannot read"],
    ),
    "namespace": (
        ["--namespace", "bad-ns"],
        ["--namespace bad-ns: ", "must be absolute", "accepted an absolute namespace"],
    ),
    "duration": (
        ["--duration", "-5"],
        ["--duration -5: ", "accepted a number of seconds in (0, inf)"],
    ),
    "realtime-controller": (
        ["--mode", "realtime", "--controller", "nosuch"],
        ["--controller nosuch: ", "accepted one of bcsm-hinf, bcsm-ref13, pid"],
    ),
}


def _run(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    environ = dict(os.environ if env is None else env)
    environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return subprocess.run(
        args, cwd=cwd, env=environ, capture_output=True, text=True, timeout=TIMEOUT_S, check=False
    )


def _listing(root: Path) -> list[str]:
    return sorted(str(path.relative_to(root)) for path in root.rglob("*"))


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A working directory with the bags/ and out/runs/ a checkout has (a run writes there by default)."""
    cwd = tmp_path / "cwd"
    (cwd / "bags").mkdir(parents=True)
    (cwd / "out" / "runs").mkdir(parents=True)
    return cwd


def _refused(proc: subprocess.CompletedProcess[str], prefix: str) -> str:
    """The one line of a refused start (exit 2, nothing on stdout)."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(prefix), lines[0]
    assert proc.stdout == "", proc.stdout  # no "run: ..." line, no progress
    return lines[0]


@pytest.mark.parametrize("case", sorted(CASES))
def test_eh_bringup_refuses_a_bad_value_before_anything_starts(case: str, workdir: Path) -> None:
    args, fragments = CASES[case]
    before = _listing(workdir)
    line = _refused(_run([executable("eh-bringup"), "run", *args], workdir), "eh-bringup: error: ")
    for fragment in fragments:
        assert fragment in line, line
    assert _listing(workdir) == before


def test_a_missing_params_file_is_named_once(workdir: Path) -> None:
    before = _listing(workdir)
    line = _refused(
        _run([executable("eh-bringup"), "run", "--params-file", "/nope.yaml"], workdir), "eh-bringup: error: "
    )
    assert line == "eh-bringup: error: --params-file /nope.yaml: cannot read (No such file or directory)"
    assert _listing(workdir) == before


def test_a_bad_value_in_the_params_file_names_the_file(workdir: Path, tmp_path: Path) -> None:
    sections = bringup.load_params_file(bringup.preset_file("realtime"))
    sections["controller_node"]["stale_timeout_s"] = 5.0
    path = write_params_file(tmp_path / "mine.yaml", sections)
    before = _listing(workdir)
    args = [executable("eh-bringup"), "run", "--mode", "realtime", "--params-file", str(path)]
    line = _refused(_run(args, workdir), "eh-bringup: error: ")
    assert line.startswith(f"eh-bringup: error: --params-file {path}: controller_node.stale_timeout_s: 5.0 ")
    assert "accepted a number in [0.0001, 1]" in line
    assert _listing(workdir) == before


def test_the_shipped_presets_and_layouts_pass_the_check() -> None:
    """The check refuses nothing a good run passes (every preset, layout, with and without recorder)."""
    for mode in bringup.MODES:
        for layout in bringup.LAYOUTS:
            if layout == "driver" and mode != "realtime":
                continue
            for record in (True, False):
                bringup.check_params(bringup.RunOptions(mode=mode, layout=layout, record=record))
    bringup.check_params(bringup.RunOptions(controller="pid", reference="sine", overrides="{u_max: 0.01}"))
    bringup.check_params(bringup.RunOptions(namespace="/rig_2/eh", preset="paper"))


def test_the_check_uses_what_each_node_declares() -> None:
    """One source: the names the check knows for each node are those in node_parameters.yaml, which
    tests/system/test_ros_params_unknown.py compares with what the constructed nodes declare."""
    schema = yaml.safe_load(
        (Path(bringup.__file__).parents[2] / "config" / "node_parameters.yaml").read_text()
    )
    for node, load in NODE_CHECKS.items():
        specs, _ = load()
        assert sorted(specs) == sorted(schema[node]), node


# --- the nodes and the container started alone (ros2 run), a bad -p value -------------------------------

NODE_CASES = {
    "controller-choice": (
        ["controller_node", "--ros-args", "-p", "controller_kind:=nosuch"],
        ["controller_kind: 'nosuch' is not accepted", "accepted one of bcsm-hinf, bcsm-ref13, pid"],
    ),
    "controller-range": (
        ["controller_node", "--ros-args", "-p", "stale_timeout_s:=-1.0"],
        ["stale_timeout_s out of range", "Min: 0.0001, Max: 1.0", "value: -1.0"],
    ),
    "controller-overrides": (
        ["controller_node", "--ros-args", "-p", "controller_overrides:=u_max"],
        ["controller_overrides: expected a YAML mapping"],
    ),
    "controller-preset": (
        ["controller_node", "--ros-args", "-p", "controller_preset:=nosuch"],
        ["no preset 'nosuch'", "accepted one of tuned, paper, realtime, driver"],
    ),
    "reference": (
        ["reference_node", "--ros-args", "-p", "kind:=nosuch"],
        ["kind: 'nosuch' is not accepted", "accepted one of '', chen, hold"],
    ),
    "simulator": (
        ["plant_sim_node", "--ros-args", "-p", "command_timing:=later"],
        ["command_timing: 'later' is not accepted", "accepted one of arrival, next_period"],
    ),
    "recorder": (
        ["recorder_node", "--ros-args", "-p", "compression:=foo", "-p", "output:=bag"],
        ["compression: 'foo' is not accepted", "accepted one of lz4, none, zstd"],
    ),
    "container": (
        ["container", "--nodes", "controller", "--ros-args", "-p", "controller_kind:=nosuch"],
        ["controller_kind: 'nosuch' is not accepted", "accepted one of bcsm-hinf, bcsm-ref13, pid"],
    ),
    "namespace": (
        ["reference_node", "--ros-args", "-r", "__ns:=bad-ns"],
        ["Couldn't parse remap rule: '-r __ns:=bad-ns'"],
    ),
    "container-namespace": (
        ["container", "--ros-args", "-r", "__ns:=bad-ns"],
        ["Couldn't parse remap rule: '-r __ns:=bad-ns'"],
    ),
}


@pytest.mark.ros
@pytest.mark.parametrize("case", sorted(NODE_CASES))
def test_a_node_started_with_a_bad_value_exits_2_with_one_line(
    case: str, workdir: Path, ros_env: dict[str, str]
) -> None:
    argv, fragments = NODE_CASES[case]
    program = argv[0]
    before = _listing(workdir)
    proc = _run([executable(program), *argv[1:]], workdir, ros_env)
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = proc.stderr.strip().splitlines()
    # rcl may log its own [WARN]/[ERROR] lines first; the reason is one line of the program's, the last.
    own = [line for line in lines if line.startswith(f"{program}: ")]
    assert len(own) == 1, proc.stderr[-3000:]
    assert lines[-1] == own[0], proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in own[0], own[0]
    assert _listing(workdir) == before  # the recorder refused before it created its bag folder


# --- the summary's counters --------------------------------------------------------------------------------


def test_the_summary_explains_the_controller_counters_where_it_prints_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A good real-time run's ``missed_deadlines_total=3002`` of 60050 ticks is said to be the host's
    scheduling, with the figures that say whether the run was good (faults_total, the tracking)."""
    from eh_msgs_py import diagnostics as diag

    values = {
        diag.KEY_TICKS_TOTAL: "60050",
        diag.KEY_MISSED_TOTAL: "3002",
        diag.KEY_SAFE_TICKS_TOTAL: "12",
        diag.KEY_REJECTED_TOTAL: "0",
        "faults_total": "0",
    }
    status = diag.StatusReport(diag.CONTROLLER_STATUS, diag.OK, "tracking", values)
    result = bringup.RunResult(
        tmp_path, None, tmp_path / "controller.csv", {"container": 0}, 60.0, {status.name: status}, True, 0
    )
    bringup.summarise(result, 60.0, "realtime")
    out = capsys.readouterr().out.splitlines()
    counters = next(i for i, line in enumerate(out) if line.startswith("[eh-bringup] controller: "))
    assert "missed_deadlines_total=3002" in out[counters]
    assert "faults_total=0" in out[counters]
    note = out[counters + 1]
    assert "missed_deadlines_total: ticks that started over 1.5 periods after the one before" in note
    assert "5 % here" in note
    assert "this host's scheduling" in note
    assert "Whether the run was good: faults_total (0: the watchdog never stopped the law)" in note
    assert "the tracking error below" in note
