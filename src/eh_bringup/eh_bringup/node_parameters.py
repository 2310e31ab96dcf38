"""The parameters each node of the loop declares, to refuse a run's unknown ones before anything starts.

rclpy ignores an override of a parameter that a node never declares, so
``eh-bringup run --param plant_sim_node.no_such=1`` or a typo in a params
file would run as if nothing was said. Each node refuses such a parameter
at start (:func:`eh_msgs_py.runtime.startup.check_parameter_overrides`, exit 2);
``eh-bringup`` checks the same before it starts any process, against the
names in ``eh_bringup/config/node_parameters.yaml`` (and the shipped
presets' names), with the same rule (:func:`eh_msgs_py.params.check_known_parameters`):
``use_sim_time`` and ``qos_overrides.*`` are always accepted, nested
sections are dotted names (``limits.max_command``).

The YAML is what the nodes declare, written by this module's command (it
constructs each node in this process, on a leased ROS domain, and reads
its declared parameters; tests/system/test_ros_params_unknown.py runs ``--check``):

    python -m eh_bringup.node_parameters --write    # after adding or removing a node parameter
    python -m eh_bringup.node_parameters --check    # exit 1 when a declared parameter is not listed
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from eh_msgs_py.config import config_file
from eh_msgs_py.params import STANDARD_PARAMETERS, ParameterError, check_known_parameters, flatten

SCHEMA_FILE = "node_parameters.yaml"
PRESETS = ("lockstep.yaml", "realtime.yaml")
WILDCARD = "/**"
"""A params file section that applies to every node (rcl's wildcard)."""

_HEADER = """\
# Every parameter each node of the loop declares (use_sim_time and qos_overrides.* aside): eh-bringup
# refuses a --param or params-file entry that is not here, before it starts anything. Written by
#   python -m eh_bringup.node_parameters --write
# which constructs each node and lists what it declared (tests/system/test_ros_params_unknown.py checks it).
"""


def declared_parameters() -> dict[str, frozenset[str]]:
    """Node name -> the parameter names it declares: the schema file and the shipped presets."""
    schema = yaml.safe_load(config_file("eh_bringup", SCHEMA_FILE).read_text(encoding="utf-8")) or {}
    known = {str(node): set(map(str, names)) for node, names in schema.items()}
    for preset in PRESETS:
        for node, section in (yaml.safe_load(config_file("eh_bringup", preset).read_text()) or {}).items():
            known.setdefault(node_of_section(str(node)), set()).update(
                flatten(section.get("ros__parameters", {}))
            )
    return {node: frozenset(names) for node, names in known.items()}


def node_of_section(section: str) -> str:
    """The node a params file section is for: ``/ns/controller_node`` and ``controller_node`` alike."""
    return section if section == WILDCARD else section.rstrip("/").rsplit("/", 1)[-1]


def check_run_parameters(
    params: Mapping[str, Mapping[str, Any]], nodes: Sequence[str], known: Mapping[str, frozenset[str]]
) -> None:
    """ParameterError (one line) for a section of no node in ``nodes`` or a parameter its node lacks.

    ``params`` maps a section (node name, or ``/**`` for every node) to its
    parameters (nested mappings allowed); ``known`` as
    :func:`declared_parameters` gives it.
    """
    for section, values in params.items():
        node = node_of_section(str(section))
        names = flatten(values)
        if node == WILDCARD:
            for target in nodes:
                check_known_parameters(target, names, known.get(target, ()))
            continue
        if node not in nodes:
            raise ParameterError(f"{section}: unknown node; the loop's nodes are {', '.join(nodes)}")
        check_known_parameters(node, names, known.get(node, ()))


def introspect() -> dict[str, list[str]]:
    """What each node declares, by constructing it here (a development tool: this starts the nodes)."""
    from eh_msgs_py.runtime.environment import lease_domain, local_ros_env  # noqa: PLC0415 - rclpy only for this tool

    with lease_domain() as lease, tempfile.TemporaryDirectory() as tmp:
        os.environ.update(local_ros_env(lease.domain_id, force=True))
        import rclpy  # noqa: PLC0415
        import rclpy.utilities  # noqa: PLC0415

        from eh_bag.recorder_node import Recorder  # noqa: PLC0415
        from eh_controller.node import ControllerNode  # noqa: PLC0415
        from eh_plant_sim.node import PlantSimNode  # noqa: PLC0415
        from eh_reference.node import ReferenceNode  # noqa: PLC0415

        # The recorder opens its bag when constructed: into the temporary folder.
        rclpy.init(args=["node_parameters", "--ros-args", "-p", f"output:={Path(tmp) / 'bag'}"])
        out: dict[str, list[str]] = {}
        try:
            for factory in (ControllerNode, ReferenceNode, PlantSimNode, Recorder):
                node = factory()
                try:
                    names = set(node.list_parameters([], 0).names) - set(STANDARD_PARAMETERS)
                    out[node.get_name()] = sorted(names)
                finally:
                    if isinstance(node, Recorder):
                        node.finish()
                    node.destroy_node()
        finally:
            rclpy.utilities.try_shutdown()
            shutil.rmtree(Path(tmp) / "bag", ignore_errors=True)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``--write`` the schema from the nodes, or ``--check`` it (exit 1 with the difference)."""
    parser = argparse.ArgumentParser(prog="python -m eh_bringup.node_parameters", description=__doc__)
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help=f"write config/{SCHEMA_FILE}")
    action.add_argument("--check", action="store_true", help="compare the nodes with the file")
    args = parser.parse_args(argv)
    found = introspect()
    path = config_file("eh_bringup", SCHEMA_FILE)
    if args.write:
        path.write_text(_HEADER + yaml.safe_dump(found, sort_keys=False), encoding="utf-8")
        print(f"wrote {path}")
        return 0
    written = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    missing = False
    for node in sorted(set(found) | set(written)):
        declared, listed = set(found.get(node, ())), set(written.get(node) or ())
        if declared - listed:
            # eh-bringup would refuse these although the node takes them.
            print(f"{node}: declared but not listed: {', '.join(sorted(declared - listed))}", file=sys.stderr)
            missing = True
        if listed - declared:
            # Harmless meanwhile: eh-bringup lets them through and the node refuses them at start.
            print(
                f"{node}: listed but no longer declared: {', '.join(sorted(listed - declared))}",
                file=sys.stderr,
            )
    if missing or found.keys() != written.keys():
        print(f"{path} is out of date: python -m eh_bringup.node_parameters --write", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
