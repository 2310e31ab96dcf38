"""package.xml declares what the code imports (REP-149), and the packages form no cycle.

`rosdep install --from-paths src` installs what the manifests declare, nothing
else: an import that no manifest declares works here (requirements.txt pins
everything) and fails on a fresh Jazzy machine. So every import of every
module of a package (parsed with ast, not executed; the standard library
excluded through ``sys.stdlib_module_names``) must map to a dependency of that
package:

- a workspace package or a ROS package (installed here from a ``ros-<name>``
  distribution): the rosdep key is the package name;
- anything else: the rosdep key of :data:`IMPORT_KEYS`, which are keys of
  rosdistro's rosdep/python.yaml, or keys of the workspace's own rosdep source
  ``rosdep.yaml`` (pip-only packages that rosdistro has no key for), whose pip
  packages requirements.txt pins.

setup.py's imports are build tool dependencies. tests/ is run by colcon for
every package (colcon.meta), so what it imports must be declared by some
package (a test or exec dependency).
"""

from __future__ import annotations

import ast
import graphlib
import importlib.metadata
import re
import sys
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
ROSDEP_SOURCE = ROOT / "rosdep.yaml"

ROSDISTRO_KEYS = frozenset(
    {
        "python3-numpy",
        "python3-scipy",
        "python3-yaml",
        "python3-matplotlib",
        "python3-tqdm",
        "python3-numba",
        "python3-rosbags-pip",
        "mcap-ros2-support",
        "python3-pytest",
        "python3-pytest-timeout",
        "python3-setuptools",
    }
)
"""Keys of rosdistro's rosdep/python.yaml used here (looked up in ros/rosdistro, August 2026)."""

IMPORT_KEYS = {
    # rosdistro rosdep/python.yaml
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "numba": "python3-numba",
    "rosbags": "python3-rosbags-pip",
    "mcap_ros2": "mcap-ros2-support",
    "pytest": "python3-pytest",
    "setuptools": "python3-setuptools",
    # the workspace's rosdep.yaml (no rosdistro key)
    "mcap": "python3-mcap-pip",
    "backports.zstd": "python3-backports-zstd-pip",
    "foxglove": "python3-foxglove-sdk-pip",
    "websockets": "python3-websockets-pip",
    "urdf_parser_py": "python3-urdfdom-py",
    "dask": "python3-dask",
    "distributed": "python3-distributed",
    "pyarrow": "python3-pyarrow-pip",
}
"""Import name (top-level module, or the dotted name of a namespace package) -> rosdep key."""
NAMESPACE_PACKAGES = ("backports",)

RUNTIME_ONLY = {
    "eh_bringup": {"ros2launch": "launch/eh_loop.launch.xml is an XML launch file (ros2 launch, launch_xml)"},
    "eh_bag": {
        "python3-dask": "eh-bag season imports distributed, which runs on dask (its task graphs)",
        "std_msgs": "recorder_node records a ros2_control rig's Float64MultiArray commands",
    },
}
"""Declared dependencies that no module imports, and why they are needed anyway."""

RUN_DEPENDS = ("depend", "exec_depend")
BUILD_DEPENDS = ("depend", "build_depend", "buildtool_depend")
TEST_DEPENDS = ("depend", "test_depend")
ALL_DEPENDS = (
    "depend",
    "build_depend",
    "buildtool_depend",
    "exec_depend",
    "test_depend",
    "build_export_depend",
)

NODE_PACKAGES = ("eh_controller", "eh_plant_sim", "eh_reference")
CONTRACT = "eh_msgs_py"


def manifest(package: str, kinds: tuple[str, ...]) -> set[str]:
    """The dependency keys of ``kinds`` (tag names) in ``src/<package>/package.xml``."""
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {str(el.text).strip() for kind in kinds for el in root.iter(kind)}


def import_names(path: Path) -> dict[str, int]:
    """Absolute imports of one file: top-level module (dotted for namespace packages) -> first line."""
    names: dict[str, int] = {}
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module]
        else:
            continue
        for module in modules:
            parts = module.split(".")
            name = ".".join(parts[:2]) if parts[0] in NAMESPACE_PACKAGES else parts[0]
            names.setdefault(name, node.lineno)
    return names


@cache
def _distributions() -> dict[str, list[str]]:
    return dict(importlib.metadata.packages_distributions())


def rosdep_key(name: str) -> str | None:
    """The rosdep key of import ``name``; None for the standard library; KeyError when unknown."""
    top = name.split(".", maxsplit=1)[0]
    if top in sys.stdlib_module_names:
        return None
    if name in PACKAGES:
        return name
    if name in IMPORT_KEYS:
        return IMPORT_KEYS[name]
    if "ros-" + name.replace("_", "-") in _distributions().get(top, []):
        return name  # a ROS package: module name = package name = rosdep key
    raise KeyError(name)


def module_files(package: str) -> list[Path]:
    """The package's Python modules (its Python package and any Python launch files)."""
    base = SRC / package
    return sorted((base / package).rglob("*.py")) + sorted((base / "launch").glob("*.py"))


def _where(path: Path, line: int) -> str:
    return f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}:{line}"


def required(files: list[Path], own: str | None = None) -> tuple[dict[str, str], list[str]]:
    """(rosdep key -> first place it is imported, imports without a known key) of ``files``.

    Modules next to the files (tests' ``conftest``) are local, not dependencies; so are the tests'
    shared ``helpers`` (a package on the tests' ``pythonpath``).
    """
    keys: dict[str, str] = {}
    unknown: list[str] = []
    for path in files:
        local = {p.stem for p in path.parent.glob("*.py")} | {"helpers"}
        for name, line in import_names(path).items():
            if name in local:
                continue
            try:
                key = rosdep_key(name)
            except KeyError:
                unknown.append(f"{_where(path, line)}: {name}")
                continue
            if key is not None and key != own:
                keys.setdefault(key, _where(path, line))
    return keys, unknown


@pytest.mark.parametrize("package", PACKAGES)
def test_every_import_is_declared(package: str) -> None:
    keys, unknown = required(module_files(package), own=package)
    assert not unknown, f"imports with no known rosdep key (add one to IMPORT_KEYS / rosdep.yaml): {unknown}"
    declared = manifest(package, RUN_DEPENDS)
    missing = {key: where for key, where in keys.items() if key not in declared}
    assert not missing, f"{package}/package.xml lacks <exec_depend> for: {missing}"


@pytest.mark.parametrize("package", PACKAGES)
def test_setup_py_imports_are_build_tools(package: str) -> None:
    keys, unknown = required([SRC / package / "setup.py"], own=package)
    assert not unknown
    missing = sorted(set(keys) - manifest(package, BUILD_DEPENDS))
    assert not missing, f"{package}/package.xml lacks <buildtool_depend> for: {missing}"


@pytest.mark.parametrize("package", PACKAGES)
def test_every_runtime_dependency_is_used(package: str) -> None:
    keys, _ = required(module_files(package), own=package)
    unused = manifest(package, RUN_DEPENDS) - set(keys) - set(RUNTIME_ONLY.get(package, {}))
    assert not unused, f"{package}/package.xml declares what no module imports: {sorted(unused)}"


def test_test_imports_are_declared() -> None:
    files = sorted((ROOT / "tests").rglob("*.py"))
    assert len(files) > 80, files  # every test folder is read, not only the top one
    keys, unknown = required(files)
    assert not unknown
    declared = set(PACKAGES).union(*(manifest(p, TEST_DEPENDS + RUN_DEPENDS) for p in PACKAGES))
    missing = {key: where for key, where in keys.items() if key not in declared}
    assert not missing, f"tests/ imports what no package declares (test_depend): {missing}"


@pytest.mark.parametrize("package", PACKAGES)
def test_launch_files_name_declared_packages(package: str) -> None:
    declared = manifest(package, RUN_DEPENDS)
    for launch in sorted((SRC / package / "launch").glob("*.launch.xml")):
        used = {str(el.get("pkg")) for el in ET.parse(launch).getroot().iter("node")} - {package}
        assert used <= declared, (
            f"{launch.name} starts nodes of undeclared packages {sorted(used - declared)}"
        )


def test_the_recorder_declares_the_message_packages_it_imports_by_name() -> None:
    """recorder_node imports each contract topic's message module with importlib (invisible to ast)."""
    from eh_msgs_py import topics

    packages = {topic.type_name.split("/", maxsplit=1)[0] for topic in topics.ALL_TOPICS}
    assert packages <= manifest("eh_bag", RUN_DEPENDS), sorted(packages - manifest("eh_bag", RUN_DEPENDS))


def test_package_graph_has_no_cycle_and_nodes_meet_only_in_the_contract() -> None:
    graph = {p: manifest(p, ALL_DEPENDS) & set(PACKAGES) for p in PACKAGES}
    order = list(graphlib.TopologicalSorter(graph).static_order())  # CycleError on a cycle
    assert order.index(CONTRACT) < min(order.index(p) for p in PACKAGES if p != CONTRACT)
    assert graph[CONTRACT] == set()
    for package in NODE_PACKAGES:
        assert graph[package] == {CONTRACT}, f"{package} may depend on {CONTRACT} only, not {graph[package]}"


def test_the_cycle_check_sees_a_cycle() -> None:
    with pytest.raises(graphlib.CycleError):
        list(graphlib.TopologicalSorter({"eh_bag": {"eh_bringup"}, "eh_bringup": {"eh_bag"}}).static_order())


def _pinned() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines():
        match = re.match(r"^([A-Za-z0-9._-]+)(\[[^\]]*\])?==(\S+)", line.strip())
        if match:
            pins[match.group(1).lower().replace("_", "-").replace(".", "-")] = match.group(3)
    return pins


def test_workspace_rosdep_keys_are_pip_packages_pinned_in_requirements() -> None:
    source = yaml.safe_load(ROSDEP_SOURCE.read_text(encoding="utf-8"))
    pins = _pinned()
    custom = set(IMPORT_KEYS.values()) - ROSDISTRO_KEYS
    assert custom == set(source), f"rosdep.yaml must define exactly {sorted(custom)}"
    for key, rules in source.items():
        for os_name in ("ubuntu", "debian"):
            packages = rules[os_name]["pip"]["packages"]
            for pip_name in packages:
                normal = pip_name.lower().replace("_", "-").replace(".", "-")
                assert normal in pins, f"rosdep.yaml {key}: {pip_name} is not pinned in requirements.txt"


def test_undeclared_import_fails(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("import os\nimport numpy\nfrom sensor_msgs.msg import JointState\nimport no_such_mod\n")
    keys, unknown = required([module])
    assert set(keys) == {"python3-numpy", "sensor_msgs"}
    assert len(unknown) == 1
    assert unknown[0].endswith(": no_such_mod")
