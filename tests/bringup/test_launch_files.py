"""The launch file names only packages, executables and parameter files that exist, and the bringup
starts exactly the nodes it starts.

There is no `ros2 launch` here, so the XML is read directly: ``$(var X)`` is
substituted from the arguments (defaults or the values under test),
``$(find-pkg-share P)`` by the package's source folder (setup.py installs
``launch/`` and ``config/`` into share/P, checked below), and a node with
``if="false"`` is left out, as launch does.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from helpers.launch import launched

from eh_bringup.bringup import DRIVER_PARAMS, LAYOUTS, node_set, preset_file, process_set
from eh_msgs_py.config import config_file

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
BIN = Path(sys.executable).parent


def _console_scripts(package: str) -> list[str]:
    tree = ast.parse((SRC / package / "setup.py").read_text(encoding="utf-8"))
    names = []
    for item in ast.walk(tree):
        if (
            isinstance(item, ast.Constant)
            and isinstance(item.value, str)
            and "=" in item.value
            and ":" in item.value
        ):
            names.append(item.value.split("=")[0].strip())
    return names


CASES = [
    {"mode": mode, "use_sim": sim, "record": record, "layout": layout}
    for mode in ("realtime", "lockstep")
    for sim in ("true", "false")
    for record in ("true", "false")
    for layout in LAYOUTS
    # layout driver (the simulator as a stand-in driver) is eh-bringup's only; on a rig: use_sim:=false
    if not (mode == "lockstep" and sim == "false") and layout != "driver"
]


@pytest.mark.parametrize("args", CASES, ids=lambda a: "-".join(a.values()))
def test_launch_names_existing_packages_executables_and_params(args: dict[str, str]) -> None:
    nodes = launched(args)
    assert nodes, "the launch file starts no node"
    for package, exe, _, name, files in nodes:
        assert (SRC / package / "package.xml").is_file(), f"no package {package}"
        assert exe in _console_scripts(package), f"{package} declares no executable {exe}"
        assert (BIN / exe).is_file(), f"{exe} is not installed in {BIN}"
        assert files, f"{name} gets no parameter file"
        # The first file (the preset) has every node's section; driver.yaml the controller's only.
        for path in files[:1]:
            assert path.is_file(), f"{name}: no parameter file {path}"
            sections = yaml.safe_load(path.read_text(encoding="utf-8"))
            # A container (no name of its own: launch's name would rename every node in it) hosts
            # the nodes its --nodes names, each reading its own section.
            for hosted in [name] if name else _hosted(args):
                # /**/<node>: the section applies in any namespace (the launch file pushes one).
                section = sections.get(f"/**/{hosted}", {})
                assert "ros__parameters" in section, f"{path} has no section /**/{hosted}"
            # setup.py installs config/*.yaml into share/<pkg>/config: the file must match that glob.
            assert path.parent.name == "config"
            assert path.suffix == ".yaml"
    mode = args["mode"]
    plant_elsewhere = mode == "realtime" and (args["use_sim"] != "true" or args["layout"] != "composed")
    driver = config_file("eh_bringup", DRIVER_PARAMS)
    for _, _, _, name, files in nodes:
        # The same files as the bringup (build_params): the preset, and driver.yaml over it when the
        # plant is in another process (a preset listed twice is loaded twice, harmlessly).
        assert files[0] == preset_file(mode), "the launch file and the bringup must load the same preset"
        if name in ("", "controller_node"):
            assert files[1] == (driver if plant_elsewhere else files[0]), files


def _hosted(args: dict[str, str]) -> list[str]:
    """The node names the bringup's container hosts for ``args``."""
    processes = process_set(
        simulator=args["use_sim"] == "true",
        record=args["record"] == "true",
        layout=args["layout"],
        mode=args["mode"],
    )
    return [n.name for p in processes if p.executable == "container" for n in p.nodes]


@pytest.mark.parametrize("args", CASES, ids=lambda a: "-".join(a.values()))
def test_bringup_starts_the_same_processes_as_the_launch_file(args: dict[str, str]) -> None:
    from_launch = sorted((p, e, a) for p, e, a, _, _ in launched(args))
    sim, record = args["use_sim"] == "true", args["record"] == "true"
    processes = process_set(simulator=sim, record=record, layout=args["layout"], mode=args["mode"])
    from_bringup = sorted((p.package, p.executable, " ".join(p.args)) for p in processes)
    assert from_launch == from_bringup
    cli = (
        [str(BIN / "eh-bringup"), "nodes", "--layout", args["layout"], "--mode", args["mode"]]
        + ([] if sim else ["--no-sim"])
        + ([] if record else ["--no-record"])
    )
    printed = subprocess.run(cli, capture_output=True, text=True, check=True).stdout.split("\n")
    expected = sorted(
        " ".join([p.package, p.executable, *p.args]) + ": " + ", ".join(n.name for n in p.nodes)
        for p in processes
    )
    assert sorted(line for line in printed if line.strip()) == expected
    # Every node of the run, wherever it is hosted: the loop, and the recorder when recording.
    hosted = sorted(n.name for p in processes for n in p.nodes)
    assert hosted == sorted(n.name for n in node_set(simulator=sim, record=record))


def test_setup_installs_launch_and_config() -> None:
    setup = (SRC / "eh_bringup" / "setup.py").read_text(encoding="utf-8")
    assert "launch/*.launch.*" in setup
    assert "config/*.yaml" in setup


@pytest.mark.parametrize(
    ("simulator", "layout", "recorder_process", "recorder_in_container"),
    [
        (True, "composed", False, True),  # the simulation: the container publishes to no other process
        (True, "composed", True, False),  # the bench's comparison (-recproc)
        (False, "composed", False, False),  # a hardware driver elsewhere: beside the container
        (True, "driver", False, False),
        (True, "processes", False, False),
    ],
)
def test_where_the_recorder_runs_in_real_time(
    simulator: bool, layout: str, recorder_process: bool, recorder_in_container: bool
) -> None:
    processes = process_set(
        simulator=simulator, layout=layout, mode="realtime", recorder_process=recorder_process
    )
    hosts = {n.name: p.executable for p in processes for n in p.nodes}
    assert (hosts["recorder_node"] == "container") is recorder_in_container
    assert hosts["controller_node"] == ("controller_node" if layout == "processes" else "container")
