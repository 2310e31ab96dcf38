"""The commands the README and the docs show, run for real as the installed console scripts.

tests/workspace/test_docs_commands.py parses every documented command; a command that
parses and then fails passes there. Here each documented command that takes
under about 30 s on this machine runs verbatim (``.venv/bin/NAME`` of this
checkout, in a scratch folder where ``bags/`` is the repository's) and must
succeed and produce what the docs say; the ``--help`` of every console script
a user runs too. Every other documented command is listed in PARSE_ONLY with
the reason it is only parsed; a documented command in neither list fails, so
a new one is run or its reason is given.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from test_docs_commands import ALL_COMMANDS  # type: ignore[import-not-found]

from eh_bringup.processes import executable

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT_S = 180.0

# Run for real: the documented command line (as shown, joined) -> what its success must show.
RUN = {
    ".venv/bin/eh-bag info bags/reference": "the reference bag's topics",
    ".venv/bin/eh-bag report bags/reference --out out/reference-report": "report.json, 0.036 mm",
    ".venv/bin/eh-bag replay bags/reference --preset paper": "the paper preset's replayed commands",
    ".venv/bin/eh-bag identify bags/reference --out out/plant.yaml": "a plant file",
    ".venv/bin/eh-sim --duration 20 --csv run.csv --plot run.png": "20 s offline, CSV and plot",
    ".venv/bin/eh-bringup nodes --layout composed": "the container's nodes",
    ".venv/bin/eh-bringup nodes --layout processes --no-sim": "three processes, no simulator",
}
PARSE_ONLY = {
    "make demo": "builds the venv and runs the demo: the lead's fresh-clone check",
    "make test": "the whole suite",
    "colcon build --symlink-install": "needs apt ROS (colcon); tests/workspace/test_workspace_colcon.py",
    "colcon build": "needs apt ROS (colcon); tests/workspace/test_workspace_colcon.py",
    "ros2 ": "needs apt ROS (the ros2 CLI); the launch file: tests/bringup/test_launch_files.py",
    ".venv/bin/eh-sim --controller bcsm-hinf --compare pid --plot compare.png": (
        "~20 s on this loaded host; the same comparison: tests/bringup/test_offline_cli.py"
    ),
    ".venv/bin/eh-sim --duration 20 --plot run.png": "the README's eh-sim run without --csv, which runs",
    ".venv/bin/eh-bringup run --mode lockstep --duration 10": (
        "a 10 s lockstep run through the nodes, the demo's; runs in tests/system/test_ros_lockstep.py"
    ),
    ".venv/bin/eh-bringup run --mode realtime --duration 30 --layout processes": "30 s of real time",
    ".venv/bin/eh-bringup run --mode realtime --no-sim --duration 60": "60 s, needs a hardware driver",
    ".venv/bin/eh-bag recover bags/killed-run": "names a bag of the reader's own killed run",
    "eh-bringup run --mode lockstep --duration 10 --no-record": (
        "10 s lockstep with rig sensors: tests/system/test_ros_sensors_lockstep.py runs that loop"
    ),
    "eh-bringup run --mode lockstep --duration 20 --reference excitation": (
        "the identification chain on a fresh 20 s bag: tests/bag/test_bag_identify.py records one through "
        "the nodes and runs identify and replay --design-from on it; the two run here on bags/reference"
    ),
    "eh-bag identify bags/ident": "on the chain's bag (above); identify runs here on bags/reference",
    "eh-bag replay bags/ident --design-from plant.yaml": "runs here on bags/reference (below)",
    "eh-sim --plant-config plant.yaml --design-from plant.yaml": "eh-sim --design-from: test_bag_identify.py",
    "eh-bringup run --mode lockstep --param controller_node.design_from=plant.yaml": (
        "a 10 s lockstep run; the parameter: tests/bag/test_bag_identify.py"
    ),
    ".venv/bin/eh-bringup run --mode lockstep --duration 10 --urdf": (
        "a 10 s lockstep run; --urdf (the topic, the refusal, LIMIT): tests/system/test_ros_envelope.py"
    ),
    ".venv/bin/eh-bringup run --mode realtime --no-sim --urdf": "60 s, needs a hardware driver",
    ".venv/bin/eh-bringup run --mode realtime --no-sim --ros2-control": (
        "needs a ros2_control rig: tests/system/test_ros2_control.py runs it against the stand-in rig"
    ),
    "eh-bringup run --mode realtime --no-sim --ros2-control": (
        "needs a ros2_control rig: tests/system/test_ros2_control.py runs it against the stand-in rig"
    ),
    ".venv/bin/eh-bag season": (
        "tests/bag/test_bag_season.py runs the console script on a season of bags recorded through the "
        "nodes, on a local cluster and on a dask scheduler with workers"
    ),
    ".venv/bin/eh-live": (
        "a server that runs until stopped: tests/live/test_live.py runs it on a running loop and on a bag "
        "(--help runs below)"
    ),
    "eh-bringup run --mode lockstep --duration 20 --bag bags/big": (
        "the heavy rig's chain: tests/bag/test_identify_rigs.py records a lockstep run of it through the "
        "nodes"
    ),
    "eh-bag identify bags/big": (
        "the heavy rig's chain: tests/bag/test_identify_rigs.py runs identify on its bag"
    ),
    "eh-sim --plant-config big.yaml --design-from ident.yaml": (
        "the heavy rig's chain: tests/bag/test_identify_rigs.py checks the recommended design on the true rig"
    ),
    "python -m eh_bringup.bench": "benchmarks print figures and take minutes",
    ".venv/bin/python -m eh_bringup.bench": "benchmarks print figures and take minutes",
}
HELP_SCRIPTS = ("eh-sim", "eh-bringup", "eh-bag", "container", "eh-live")


def _shown(command: object) -> str:
    return shlex.join(command.argv)  # type: ignore[attr-defined]


def _classified(line: str) -> bool:
    return line in RUN or any(line == p or line.startswith(p) for p in PARSE_ONLY)


def test_every_documented_command_is_run_or_says_why_not() -> None:
    unlisted = sorted({_shown(c) for c in ALL_COMMANDS if not _classified(_shown(c))})
    assert not unlisted, f"documented commands neither run nor given a reason in PARSE_ONLY: {unlisted}"
    shown = {_shown(c) for c in ALL_COMMANDS}
    stale = sorted(set(RUN) - shown)
    assert not stale, f"RUN names commands no doc shows any more: {stale}"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch folder as the user's checkout: ``bags`` is the repository's, ``out`` is written here."""
    folder = tmp_path_factory.mktemp("docs-run")
    (folder / "bags").symlink_to(ROOT / "bags")
    return folder


_DONE: dict[str, subprocess.CompletedProcess[str]] = {}


def run_documented(line: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run ``line`` as shown (``.venv/bin/NAME``: this checkout's installed script), once per module."""
    if line not in _DONE:
        argv = shlex.split(line)
        argv[0] = executable(argv[0].removeprefix(".venv/bin/"))
        started = time.monotonic()
        _DONE[line] = subprocess.run(
            argv, cwd=cwd, capture_output=True, text=True, timeout=RUN_TIMEOUT_S, check=False
        )
        print(f"{line}: exit {_DONE[line].returncode} in {time.monotonic() - started:.1f} s")
    done = _DONE[line]
    assert done.returncode == 0, (
        f"{line}: exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    )
    return done


@pytest.mark.parametrize("script", HELP_SCRIPTS)
def test_help_of_each_console_script(script: str) -> None:
    done = subprocess.run(
        [executable(script), "--help"], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: {script}"), done.stdout[:200]


def test_bag_info_on_the_reference_bag(workdir: Path) -> None:
    out = run_documented(".venv/bin/eh-bag info bags/reference", workdir).stdout
    for topic in ("/eh/joint_states", "/eh/servovalve_command", "/eh/spool", "/diagnostics"):
        assert topic in out, out


def test_bag_report_on_the_reference_bag(workdir: Path) -> None:
    run_documented(".venv/bin/eh-bag report bags/reference --out out/reference-report", workdir)
    report = json.loads((workdir / "out" / "reference-report" / "report.json").read_text(encoding="utf-8"))
    # README: "0.036 mm through the ROS nodes in lockstep" (the committed bag is that run).
    assert report["metrics"]["rms_error_m"] == pytest.approx(0.036e-3, abs=0.0005e-3), report["metrics"]
    assert report["missing_topics"] == []
    for figure in ("tracking.png", "error.png", "control.png", "trace.csv"):
        assert (workdir / "out" / "reference-report" / figure).stat().st_size > 0, figure


def test_bag_replay_with_the_paper_preset_on_the_reference_bag(workdir: Path) -> None:
    out = run_documented(".venv/bin/eh-bag replay bags/reference --preset paper", workdir).stdout
    assert "paper" in out, out
    assert "rms" in out.lower(), out


def test_bag_identify_then_replay_design_from_on_the_reference_bag(workdir: Path) -> None:
    run_documented(".venv/bin/eh-bag identify bags/reference --out out/plant.yaml", workdir)
    plant = yaml.safe_load((workdir / "out" / "plant.yaml").read_text(encoding="utf-8"))
    assert plant["plant"]["mass"] > 0, plant
    # docs/identification.md's next step, on the same bag.
    out = run_documented(
        ".venv/bin/eh-bag replay bags/reference --design-from out/plant.yaml", workdir
    ).stdout
    assert "predicted rms error change" in out, out


def test_eh_sim_offline_run_writes_its_csv_and_plot(workdir: Path) -> None:
    out = run_documented(".venv/bin/eh-sim --duration 20 --csv run.csv --plot run.png", workdir).stdout
    assert "rms" in out.lower(), out
    rows = (workdir / "run.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) > 20_000 * 0.99, len(rows)
    assert (workdir / "run.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("line", "shown"),
    [
        (".venv/bin/eh-bringup nodes --layout composed", ("container", "controller_node", "plant_sim_node")),
        (".venv/bin/eh-bringup nodes --layout processes --no-sim", ("controller_node", "reference_node")),
    ],
)
def test_eh_bringup_nodes(workdir: Path, line: str, shown: tuple[str, ...]) -> None:
    out = run_documented(line, workdir).stdout
    for name in shown:
        assert name in out, out
    if "--no-sim" in line:
        assert "plant_sim_node" not in out, out
