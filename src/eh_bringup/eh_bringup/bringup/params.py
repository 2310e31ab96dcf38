"""A run's node parameters: the mode's preset (or ``--params-file``) with this run's overrides."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from eh_bringup.bringup.errors import ParameterError
from eh_bringup.bringup.layout import CONTROLLER, RECORDER, REFERENCE, SIMULATOR
from eh_bringup.bringup.options import MODES, RunOptions, cycle_composed
from eh_bringup.bringup.rundir import CONTROLLER_LOG
from eh_bringup.node_parameters import node_of_section
from eh_msgs_py.config import config_file
from eh_msgs_py.robot_description import parse_robot_description, read_robot_description

SIMULATOR_TOPICS = ("joint_states", "load_pressure", "spool", "clock")
"""The simulator's ``min_subscribers.<topic>`` parameters (its publishers the recorder records)."""
PROCESS_LAYOUT_SUBSCRIBERS = {"joint_states": 2, "load_pressure": 1, "spool": 1, "clock": 1, "reference": 1}
"""Lockstep, separate processes: the loop's own subscriptions of the simulator's topics (joint_states:
reference and controller; the others: controller; /clock: reference) and of ``reference`` (controller)."""
DRIVER_PARAMS = "driver.yaml"
"""Loaded over the preset in real time when the plant is in another process (a hardware driver, the
stand-in simulator, separate processes): the bcsm-hinf 'driver' law, which predicts over the period the
command waits (docs/controller.md). The launch file loads it in the same cases."""


def preset_file(mode: str) -> Path:
    """The bringup preset of ``mode`` (``eh_bringup/config/<mode>.yaml``)."""
    return config_file("eh_bringup", f"{mode}.yaml")


def load_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """The sections of a ROS params file as {node: parameters} (``/**/controller_node`` and
    ``/eh/controller_node`` read as ``controller_node``, ``/**`` kept); ParameterError naming the file."""
    try:
        loaded = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except OSError as err:
        raise ParameterError(f"{path}: cannot read ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise ParameterError(f"{path}: invalid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(loaded, dict):
        raise ParameterError(f"{path}: expected a mapping of node sections")
    sections: dict[str, dict[str, Any]] = {}
    for name, section in loaded.items():
        values = section.get("ros__parameters") if isinstance(section, dict) else None
        if not isinstance(values, dict):
            raise ParameterError(f"{path}: section {name!r} has no ros__parameters mapping")
        sections.setdefault(node_of_section(str(name)), {}).update(values)
    return sections


def build_params(options: RunOptions, run_dir: Path, bag_dir: Path | None) -> dict[str, dict[str, Any]]:
    """The per-node parameters of a run: the preset with this run's overrides."""
    params = load_params_file(options.params_file or preset_file(options.mode))
    for node in (SIMULATOR, REFERENCE, CONTROLLER):
        params.setdefault(node.name, {})["mode"] = options.mode
    # Lockstep: every follower runs on the simulator's /clock (rclpy's TimeSource); the simulator
    # owns time and never follows it.
    for node in (REFERENCE, CONTROLLER, RECORDER):
        params.setdefault(node.name, {})["use_sim_time"] = options.mode == "lockstep"
    params[CONTROLLER.name]["log_path"] = str(run_dir / CONTROLLER_LOG)
    if options.mode == "lockstep":
        params[SIMULATOR.name]["duration_s"] = float(options.duration)
    if (
        options.mode == "realtime"
        and not cycle_composed(options)
        and options.preset is None
        and options.controller in (None, params[CONTROLLER.name].get("controller_kind", "bcsm-hinf"))
        and params[CONTROLLER.name].get("controller_kind", "bcsm-hinf") == "bcsm-hinf"
    ):
        # The plant is in another process: its commands act a period late at best.
        for name, values in load_params_file(config_file("eh_bringup", DRIVER_PARAMS)).items():
            params.setdefault(name, {}).update(values)
    if options.layout == "driver":
        params[SIMULATOR.name]["command_timing"] = "next_period"
    if options.controller:
        controller = params[CONTROLLER.name]
        if options.preset is None and options.controller != controller.get("controller_kind", "bcsm-hinf"):
            # The file's preset belongs to the file's kind (realtime.yaml: bcsm-hinf 'realtime').
            controller["controller_preset"] = ""
        controller["controller_kind"] = options.controller
    if options.preset is not None:
        params[CONTROLLER.name]["controller_preset"] = options.preset
    if options.overrides:
        params[CONTROLLER.name]["controller_overrides"] = options.overrides
    if options.reference:
        params[REFERENCE.name]["kind"] = options.reference
    if options.urdf is not None and options.simulator:
        limits = parse_robot_description(read_robot_description(options.urdf))
        params.setdefault(SIMULATOR.name, {}).update(
            {"end_stops.lower": limits.lower, "end_stops.upper": limits.upper}
        )
    if bag_dir is not None:
        params.setdefault(RECORDER.name, {})["output"] = str(bag_dir)
        if options.ros2_control is not None:
            params[RECORDER.name]["ros2_control_file"] = str(options.ros2_control.resolve())
        params[RECORDER.name]["record_clock"] = options.mode == "lockstep"
    if options.mode == "lockstep":
        # The first step waits for every subscriber, so no node and no bag misses a sample: in the
        # container's cycle only the recorder subscribes (the loop's nodes take the samples directly);
        # with separate nodes the loop's own subscriptions too.
        recorder = int(bag_dir is not None)
        own: dict[str, int] = {} if cycle_composed(options) else PROCESS_LAYOUT_SUBSCRIBERS
        wanted = params[SIMULATOR.name].setdefault("min_subscribers", {})
        for topic in SIMULATOR_TOPICS:
            wanted[topic] = int(wanted.get(topic, 0)) + own.get(topic, 0) + recorder
        reference = params[REFERENCE.name]
        reference["min_subscribers"] = (
            int(reference.get("min_subscribers", 0)) + own.get("reference", 0) + recorder
        )
    # What the presets of both modes give each parameter: the type a --param value is meant in.
    presets = [params, *(load_params_file(preset_file(m)) for m in MODES)] if options.node_params else []
    for name, extra in options.node_params.items():
        section = params.setdefault(name, {})
        for key, value in extra.items():
            known = next((p[name][key] for p in presets if key in p.get(name, {})), None)
            section[key] = typed_like(known, value)
    if bag_dir is not None:  # the bag names the plant and design files in use (eh_bag.fleet)
        filing = params.setdefault(RECORDER.name, {})
        filing.setdefault("plant_file", str(params.get(SIMULATOR.name, {}).get("config_file") or ""))
        filing.setdefault("design_file", str(params.get(CONTROLLER.name, {}).get("design_from") or ""))
    return params


def typed_like(current: Any, value: Any) -> Any:
    """``value`` (a ``--param`` value, parsed as YAML) in the type of the parameter's ``current`` value
    in the params file or the other mode's preset, where the YAML reading differs only in form:
    ``cpus=0`` is the string "0", ``stale_timeout_s=1`` the float 1.0 (rclpy refuses a value of
    another type than the declared one, and the node would exit at start). Anything else is passed
    as given."""
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(current, str) and isinstance(value, (int, float)):
        return str(value)
    if isinstance(current, float) and isinstance(value, int):
        return float(value)
    return value


def parse_param_assignments(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``NODE.NAME=VALUE`` strings as {node: {name: value}} (VALUE parsed as YAML)."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        target, sep, text = item.partition("=")
        node, dot, name = target.partition(".")
        if not sep or not dot or not node or not name:
            raise ParameterError(f"--param {item!r}: expected NODE.NAME=VALUE")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ParameterError(f"--param {item!r}: invalid value ({err})") from None
        out.setdefault(node, {})[name] = value
    return out
