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
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from eh_bringup.bringup import node_set, preset_file

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"
LAUNCH = SRC / "eh_bringup" / "launch" / "eh_loop.launch.xml"
BIN = Path(sys.executable).parent


def _substitute(text: str, args: dict[str, str]) -> str:
    text = re.sub(r"\$\(find-pkg-share (\w+)\)", lambda m: str(SRC / m.group(1)), text)
    return re.sub(r"\$\(var (\w+)\)", lambda m: args[m.group(1)], text)


def launched(args: dict[str, str]) -> list[tuple[str, str, str, list[Path]]]:
    """(package, executable, name, parameter files) of every node the launch file starts with ``args``."""
    root = ET.parse(LAUNCH).getroot()
    values = {a.get("name", ""): a.get("default", "") for a in root.iter("arg")}
    values.update(args)
    for name, value in list(values.items()):
        values[name] = _substitute(value, values)
    nodes = []
    for node in root.iter("node"):
        condition = _substitute(node.get("if", "true"), values)
        assert condition in ("true", "false"), condition
        if condition == "false":
            continue
        files = [Path(_substitute(p.get("from", ""), values)) for p in node.iter("param") if p.get("from")]
        nodes.append((node.get("pkg", ""), node.get("exec", ""), node.get("name", ""), files))
    return nodes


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
    {"mode": mode, "use_sim": sim, "record": record}
    for mode in ("realtime", "lockstep")
    for sim in ("true", "false")
    for record in ("true", "false")
    if not (mode == "lockstep" and sim == "false")
]


@pytest.mark.parametrize("args", CASES, ids=lambda a: "-".join(a.values()))
def test_launch_names_existing_packages_executables_and_params(args: dict[str, str]) -> None:
    nodes = launched(args)
    assert nodes, "the launch file starts no node"
    for package, exe, name, files in nodes:
        assert (SRC / package / "package.xml").is_file(), f"no package {package}"
        assert exe in _console_scripts(package), f"{package} declares no executable {exe}"
        assert (BIN / exe).is_file(), f"{exe} is not installed in {BIN}"
        assert files, f"{name} gets no parameter file"
        for path in files:
            assert path.is_file(), f"{name}: no parameter file {path}"
            sections = yaml.safe_load(path.read_text(encoding="utf-8"))
            assert "ros__parameters" in sections.get(name, {}), f"{path} has no section for {name}"
            # setup.py installs config/*.yaml into share/<pkg>/config: the file must match that glob.
            assert path.parent.name == "config"
            assert path.suffix == ".yaml"
    mode = args["mode"]
    for _, _, _, files in nodes:
        assert files == [preset_file(mode)], "the launch file and the bringup must load the same preset"


@pytest.mark.parametrize("args", CASES, ids=lambda a: "-".join(a.values()))
def test_bringup_starts_the_same_nodes_as_the_launch_file(args: dict[str, str]) -> None:
    from_launch = sorted((p, e, n) for p, e, n, _ in launched(args))
    sim, record = args["use_sim"] == "true", args["record"] == "true"
    from_bringup = sorted((n.package, n.executable, n.name) for n in node_set(simulator=sim, record=record))
    assert from_launch == from_bringup
    cli = (
        [str(BIN / "eh-bringup"), "nodes"]
        + ([] if sim else ["--no-sim"])
        + ([] if record else ["--no-record"])
    )
    printed = subprocess.run(cli, capture_output=True, text=True, check=True).stdout.split("\n")
    assert sorted(tuple(line.split()) for line in printed if line.strip()) == from_bringup


def test_setup_installs_launch_and_config() -> None:
    setup = (SRC / "eh_bringup" / "setup.py").read_text(encoding="utf-8")
    assert "launch/*.launch.*" in setup
    assert "config/*.yaml" in setup
