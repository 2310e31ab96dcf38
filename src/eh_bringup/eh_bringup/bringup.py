"""``eh-bringup``: the whole loop as separate processes, for a duration, in one mode; then its metrics.

    eh-bringup demo                       # lockstep, 10 s of sim time, recorded, metrics printed
    eh-bringup run --mode realtime --duration 5 --no-record
    eh-bringup run --mode lockstep --controller pid --reference sine --duration 3
    eh-bringup nodes --no-sim             # the nodes a run starts (same set as the launch file)

Each node (reference, controller, simulator, recorder) runs as its own
process in its own process group, in a ROS domain leased for the run (or
the ``ROS_DOMAIN_ID`` of the environment), loopback only unless the
environment says otherwise (:mod:`eh_msgs_py.rosenv`). Parameters: the
preset ``eh_bringup/config/<mode>.yaml`` (the file the launch file loads)
with this run's overrides, written to ``<run dir>/params.yaml``.

- lockstep: the simulator stops itself at ``--duration`` sim seconds; the
  bringup then stops the others. When recording, the simulator and the
  reference wait for the recorder's subscriptions too before the first step
  (``min_subscribers``), so the bag starts at t = 0.
- realtime: the bringup stops everything after ``--duration`` wall seconds.

Stopping is SIGINT, a bounded wait, SIGKILL (:mod:`eh_bringup.processes`),
the loop nodes first and the recorder only after they exited, so it receives
their last messages; nothing outlives the command, also on Ctrl-C or an error. While running,
the bringup listens to /diagnostics and prints progress. At the end it
prints the tracking metrics: from ``eh-bag report`` of the bag when
recording, else from the controller's per-tick log (``controller.csv``),
computed with :func:`eh_bag.metrics.tracking_metrics` (the definition of
``eh-sim``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from eh_bag.metrics import tracking_metrics
from eh_bringup.node_parameters import check_run_parameters, declared_parameters, node_of_section
from eh_bringup.processes import STOP_TIMEOUT_S, ProcessGroup, executable, ros_argv, write_params_file
from eh_bringup.run_check import PLACEHOLDER_DIR, check_duration, check_namespace, check_run_values
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, from_mapping, load_yaml
from eh_msgs_py.robot_description import JointLimits, parse_robot_description, read_robot_description
from eh_msgs_py.rosenv import DomainLease, dds_profile_env, lease_domain, local_ros_env

PROG = "eh-bringup"
MODES = topics.TIME_MODES
STARTUP_TIMEOUT_S = 60.0
"""Longest wait for the nodes to start (imports, JIT compilation, discovery) [s]."""
METRICS_START = 2.0
"""Start of the metrics window [s] after the first tick (as eh-sim)."""


@dataclass(frozen=True)
class NodeLaunch:
    """One node of the loop: ROS node name (= params file section), package, executable."""

    name: str
    package: str
    executable: str


REFERENCE = NodeLaunch("reference_node", "eh_reference", "reference_node")
CONTROLLER = NodeLaunch("controller_node", "eh_controller", "controller_node")
SIMULATOR = NodeLaunch("plant_sim_node", "eh_plant_sim", "plant_sim_node")
RECORDER = NodeLaunch("recorder_node", "eh_bag", "recorder_node")


SIMULATOR_TOPICS = ("joint_states", "load_pressure", "spool", "clock")
PROCESS_LAYOUT_SUBSCRIBERS = {"joint_states": 2, "load_pressure": 1, "spool": 1, "clock": 1, "reference": 1}
"""Lockstep, separate processes: the loop's own subscriptions of the simulator's topics (joint_states:
reference and controller; the others: controller; /clock: reference) and of ``reference`` (controller)."""
"""The simulator's ``min_subscribers.<topic>`` parameters (its publishers the recorder records)."""


LAYOUTS = ("composed", "driver", "processes")
"""composed (the default): the loop's nodes in one container process (with the simulator, in the
ordered cycle); the recorder in it too when it hosts the simulator, beside it when the plant is a
driver elsewhere (see process_set).
driver (real time): reference and controller in the container, the simulator in a process of its own
as the stand-in for a hardware driver (read-update-write: each command acts from the next period
boundary). processes: every node a process of its own."""
DRIVER_PARAMS = "driver.yaml"
"""Loaded over the preset in real time when the plant is in another process (a hardware driver, the
stand-in simulator, separate processes): the bcsm-hinf 'driver' law, which predicts over the period the
command waits (docs/controller.md). The launch file loads it in the same cases."""
CONTAINER = "container"
URDF_PUBLISHER = "robot_description_publisher"
"""Process name and console script of the URDF publisher (``--urdf``)."""
"""Process name (log file, exit code) and console script of the container."""
CONTAINER_KINDS = {
    RECORDER.name: "recorder",
    REFERENCE.name: "reference",
    CONTROLLER.name: "controller",
    SIMULATOR.name: "simulator",
}


@dataclass(frozen=True)
class ProcessLaunch:
    """One process of a run: its name (log file, exit code), console script, arguments, nodes."""

    name: str
    package: str
    executable: str
    nodes: tuple[NodeLaunch, ...]
    args: tuple[str, ...] = ()


def node_set(*, simulator: bool = True, record: bool = True) -> tuple[NodeLaunch, ...]:
    """The nodes a run starts, in start order (the recorder first so it misses nothing)."""
    nodes = [RECORDER] if record else []
    nodes += [CONTROLLER, REFERENCE]
    if simulator:
        nodes.append(SIMULATOR)
    return tuple(nodes)


def process_set(
    *,
    simulator: bool = True,
    record: bool = True,
    layout: str = "composed",
    mode: str = "lockstep",
    recorder_process: bool = False,
    ros2_control: Path | None = None,
) -> tuple[ProcessLaunch, ...]:
    """The processes a run starts, in start order, and the nodes each hosts.

    ``recorder_process``: the recorder in a process of its own also where the container hosts it by
    default (the composed simulation; the bench's comparison). ``ros2_control``: the plant is a
    ros2_control rig mapped by this file (the container hosts the adapter, eh_bringup.ros2_control).
    """
    if layout not in LAYOUTS:
        raise ParameterError(f"layout: {layout!r} is not one of {', '.join(LAYOUTS)}")
    nodes = node_set(simulator=simulator, record=record)
    if layout == "driver" and mode != "realtime":
        raise ParameterError("layout driver: the simulator as a hardware driver runs in real time only")
    if layout == "processes":
        return tuple(ProcessLaunch(n.name, n.package, n.executable, (n,)) for n in nodes)
    # The recorder in the container whenever that hosts the simulator: it then receives inside the
    # participant (lockstep: no step missed at several times real time; real time: the container's five
    # publications per period go to no other process: 0.69 against 0.96 of a core median over 4 rounds
    # with the recorder beside, docs/performance.md). Beside it when the plant is another process (a
    # hardware driver): the recorder then does not share the controller's interpreter lock.
    plant_elsewhere = layout == "driver" or not simulator
    beside = tuple(
        n
        for n in nodes
        if (n is RECORDER and (recorder_process or plant_elsewhere))
        or (n is SIMULATOR and layout == "driver")
    )
    hosted = tuple(n for n in nodes if n not in beside)
    kinds = ",".join(CONTAINER_KINDS[n.name] for n in hosted)
    rig = ("--ros2-control", str(ros2_control)) if ros2_control is not None else ()
    container = ProcessLaunch(CONTAINER, "eh_bringup", CONTAINER, hosted, ("--nodes", kinds, *rig))
    return (*(ProcessLaunch(n.name, n.package, n.executable, (n,)) for n in beside), container)


def cycle_composed(options: RunOptions) -> bool:
    """True when the run's simulator runs in the container's ordered cycle (no DDS between the loop's
    nodes: only the recorder subscribes to their topics)."""
    return options.layout == "composed" and options.simulator


def preset_file(mode: str) -> Path:
    """The bringup preset of ``mode`` (``eh_bringup/config/<mode>.yaml``)."""
    return config_file("eh_bringup", f"{mode}.yaml")


@dataclass
class RunOptions:
    """What one run does; see ``eh-bringup run --help``."""

    mode: str = "lockstep"
    duration: float = 10.0
    record: bool = True
    simulator: bool = True
    controller: str | None = None
    preset: str | None = None
    overrides: str = ""
    reference: str | None = None
    params_file: Path | None = None
    run_dir: Path | None = None
    bag_dir: Path | None = None
    node_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    progress: bool = True
    wall_timeout: float | None = None
    domain_id: int | None = None
    """ROS domain of the run (None: ``ROS_DOMAIN_ID`` of the environment, else a leased one)."""
    layout: str = "composed"
    """One of LAYOUTS."""
    recorder_process: bool = False
    """The recorder in a process of its own where the container would host it (the bench's comparison)."""
    namespace: str = topics.DEFAULT_NAMESPACE
    """Namespace of the loop's topics, pushed on every process (``-r __ns:=``); several loops in one
    ROS domain run side by side in namespaces of their own (/clock and /diagnostics stay global)."""
    urdf: Path | None = None
    """The rig's URDF: published on ``robot_description`` (latched) for the controller, and the
    simulator's end stops at its piston joint's limit (None: the joint_limits.* parameters)."""
    ros2_control: Path | None = None
    """The plant is a ros2_control rig, mapped by this YAML file (eh_msgs_py.ros2_control)."""


@dataclass
class RunResult:
    """What a run left behind, and how it ended."""

    run_dir: Path
    bag_dir: Path | None
    controller_log: Path
    exit_codes: dict[str, int]
    wall_time: float
    statuses: dict[str, diag.StatusReport]
    completed: bool
    domain_id: int
    controller_history: list[diag.StatusReport] = field(default_factory=list)
    """Every controller status received, in order (loop statistics per window)."""
    cpu_seconds: dict[str, float] = field(default_factory=dict)
    """User + system CPU time of each node process over the run (start-up excluded) [s]."""
    failure: str = ""
    """A process that exited early and why (its one-line reason from its log); empty: none did."""


def _timestamp() -> str:
    return datetime.now().strftime("%Y%m%d-%H%M%S")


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


def check_params(options: RunOptions) -> None:
    """ParameterError (one line) for a node or parameter of the params file or ``--param`` that no node has.

    Called before anything starts; see :mod:`eh_bringup.node_parameters`.
    """
    if options.ros2_control is not None:
        check_ros2_control(options)  # first: its own message names the run it needs
    if options.urdf is not None:
        try:
            read_robot_description(options.urdf)
        except ParameterError as err:
            raise ParameterError(f"--urdf {err}") from None
    check_options(options)
    source = options.params_file or preset_file(options.mode)
    label = f"--params-file {source}" if options.params_file else str(source)
    nodes = [node.name for node in (RECORDER, CONTROLLER, REFERENCE, SIMULATOR)]
    known = declared_parameters()
    try:
        sections = load_params_file(source)  # its errors name the file
    except ParameterError as err:
        raise ParameterError(f"--params-file {err}" if options.params_file else str(err)) from None
    try:
        check_run_parameters(sections, nodes, known)
    except ParameterError as err:
        raise ParameterError(f"{label}: {err}") from None
    check_run_parameters(options.node_params, nodes, known)
    if options.record and options.bag_dir is not None and options.bag_dir.exists():
        # The recorder never overwrites a bag: it would refuse at start, and the report would be the
        # old bag's.
        raise ParameterError(
            f"--bag {options.bag_dir}: exists (a bag is never overwritten); choose a new folder"
        )
    # Every value as the nodes would take it (the nodes' own declarations and checks, run_check).
    started = {n.name for proc in _processes(options) for n in proc.nodes}
    bag = PLACEHOLDER_DIR / "bag" if options.record else None
    check_run_values(options, lambda layer: build_params(layer, PLACEHOLDER_DIR, bag), label, started)
    # The reference's known bound against the soft limits, once every value is known to be good.
    check_envelope(options)


def _processes(options: RunOptions) -> tuple[ProcessLaunch, ...]:
    return process_set(
        simulator=options.simulator,
        record=options.record,
        layout=options.layout,
        mode=options.mode,
        recorder_process=options.recorder_process,
    )


def check_options(options: RunOptions) -> None:
    """ParameterError (one line) for a mode, duration, layout or namespace a run cannot have."""
    if options.mode not in MODES:
        raise ParameterError(f"--mode {options.mode}: not accepted; accepted one of {', '.join(MODES)}")
    if options.mode == "lockstep" and not options.simulator:
        raise ParameterError("lockstep mode needs the simulator (it owns time); use --mode realtime")
    check_duration(options.duration)
    _processes(options)  # the layout with the mode
    check_namespace(options.namespace)


def run_joint_limits(options: RunOptions) -> tuple[JointLimits, str]:
    """The piston's limits of a run and where they come from: the URDF (``--urdf``), else the
    controller's ``joint_limits.*`` parameters (params file, ``--param``) over the paper's cylinder."""
    if options.urdf is not None:
        return parse_robot_description(read_robot_description(options.urdf)), str(options.urdf)
    sections = [load_params_file(options.params_file or preset_file(options.mode)), options.node_params]
    values: dict[str, Any] = {}
    for section in sections:
        for key, value in section.get(CONTROLLER.name, {}).items():
            if key.startswith("joint_limits."):
                values[key.removeprefix("joint_limits.")] = float(value)
    defaults = {name: getattr(JointLimits(), name) for name in JointLimits.__dataclass_fields__}
    return from_mapping(
        JointLimits, {**defaults, **values}, prefix="joint_limits."
    ), "the joint_limits parameters"


def check_envelope(options: RunOptions) -> None:
    """ParameterError (one line) for a reference profile whose bound leaves the soft limits.

    Only where the bound is known before the run (hold, step, sine, multisine, excitation; the Chen
    attractor's is not: the controller's envelope limits it at run time).
    """
    from eh_reference.core import ReferenceConfig  # noqa: PLC0415 - the reference core only here
    from eh_reference.core.factory import profile_bounds  # noqa: PLC0415

    limits, source = run_joint_limits(options)
    sections = [load_params_file(options.params_file or preset_file(options.mode)), options.node_params]
    reference: dict[str, Any] = {}
    for section in sections:
        reference.update(section.get(REFERENCE.name, {}))
    path = reference.get("config_file") or config_file("eh_reference", "reference.yaml")
    config = load_yaml(ReferenceConfig, path)
    kind = options.reference or reference.get("kind") or config.kind
    bounds = profile_bounds(replace(config, kind=str(kind)))
    if bounds is not None and not (limits.inside_soft(bounds[0]) and limits.inside_soft(bounds[1])):
        raise ParameterError(
            f"reference {kind}: reaches [{bounds[0]:g}, {bounds[1]:g}] m, outside the soft limits "
            f"[{limits.soft_lower:g}, {limits.soft_upper:g}] m of {source}"
        )


def check_ros2_control(options: RunOptions) -> None:
    """ParameterError (one line) for a ``--ros2-control`` run that cannot start: its FILE, or the run
    around it (real time, no simulator, the composed layout)."""
    from eh_bringup import ros2_control  # noqa: PLC0415 (rclpy is imported only for a rig)

    if options.mode != "realtime" or options.simulator or options.layout != "composed":
        raise ParameterError("--ros2-control: needs --mode realtime --no-sim (layout composed)")
    assert options.ros2_control is not None
    try:
        ros2_control.load(options.ros2_control)
    except ParameterError as err:
        raise ParameterError(f"--ros2-control {err}") from None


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
            section[key] = _like(known, value)
    if bag_dir is not None:  # the bag names the plant and design files in use (eh_bag.fleet)
        filing = params.setdefault(RECORDER.name, {})
        filing.setdefault("plant_file", str(params.get(SIMULATOR.name, {}).get("config_file") or ""))
        filing.setdefault("design_file", str(params.get(CONTROLLER.name, {}).get("design_from") or ""))
    return params


def _like(current: Any, value: Any) -> Any:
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


LOG_TAIL_LINES = 3
"""How many of its last log lines eh-bringup shows for a node that exited early."""


def _reason(text: str, name: str) -> str:
    """Why a process exited, from its log: its last ``program: reason`` line (the one line each console
    script prints for a refused start: start_node, the container), else its last line."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    programs = {name, CONTAINER, *(n.executable for n in (REFERENCE, CONTROLLER, SIMULATOR, RECORDER))}
    own = [line for line in lines if line.split(": ", 1)[0] in programs]
    return (own or lines or ["no output (see its log)"])[-1]


def _log_tail(text: str, lines: int = LOG_TAIL_LINES) -> list[str]:
    """The last ``lines`` non-empty lines of a node's log (its error, when it failed at start)."""
    return [line.rstrip() for line in text.splitlines() if line.strip()][-lines:]


class _Monitor:
    """A small rclpy node in the bringup process that keeps the newest /diagnostics status per name."""

    def __init__(self, domain_id: int, namespace: str = topics.DEFAULT_NAMESPACE) -> None:
        import rclpy  # noqa: PLC0415 - only a run needs ROS in this process
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415
        from rclpy.context import Context  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
        from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

        from eh_msgs_py.qos import DIAGNOSTICS_QOS  # noqa: PLC0415

        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        # The monitor is a participant of the run too: the same DDS profile as the nodes (docs/faults.md).
        dds_profile_env(os.environ)
        self.statuses: dict[str, diag.StatusReport] = {}
        self.controller_history: list[diag.StatusReport] = []
        # /diagnostics is global and the status names carry no namespace: a loop side by side with this
        # one reports under the same names, and its controller's OK must not open this run's start gate.
        self._namespace = namespace
        self._context = Context()
        # No rclpy signal handlers: Ctrl-C must raise KeyboardInterrupt here so the finally stops the nodes.
        rclpy.init(context=self._context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self._node = rclpy.create_node("eh_bringup_monitor", context=self._context)
        self._node.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diag, DIAGNOSTICS_QOS
        )
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)

    def _on_diag(self, msg: Any) -> None:
        for status in diag.parse_diagnostics(msg):
            if not diag.in_namespace(status, self._namespace):
                continue
            self.statuses[status.name] = status
            if status.name == diag.CONTROLLER_STATUS:
                self.controller_history.append(status)

    def spin_for(self, seconds: float) -> None:
        """Handle incoming statuses for about ``seconds`` [s]."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self._executor.spin_once(timeout_sec=min(left, 0.05))

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self._executor.shutdown()
        self._node.destroy_node()
        self._context.try_shutdown()


def _progress_line(mode: str, statuses: dict[str, diag.StatusReport], elapsed: float, duration: float) -> str:
    plant = statuses.get(diag.PLANT_STATUS)
    controller = statuses.get(diag.CONTROLLER_STATUS)
    parts = []
    if mode == "lockstep":
        sim = plant.number("sim_time_s") if plant else None
        speed = plant.number("sim_seconds_per_wall_second") if plant else None
        done = f"sim {sim:5.2f}/{duration:g} s" if sim is not None else "sim starting"
        parts.append(done + (f" ({speed:.2f}x real time)" if speed else ""))
    else:
        parts.append(f"wall {elapsed:5.1f}/{duration:g} s")
    if controller is not None:
        level = diag.LEVEL_NAMES.get(controller.level, str(controller.level))
        parts.append(f"controller {level}: {controller.message}")
    return f"[{PROG}] " + ", ".join(parts)


def run_stack(options: RunOptions) -> RunResult:
    """Start the loop, run it for the duration, stop every process; never leaves one running."""
    check_params(options)
    stamp = _timestamp()
    run_dir = options.run_dir or Path("out") / "runs" / stamp
    run_dir.mkdir(parents=True, exist_ok=True)
    _clear_outputs(run_dir)
    bag_dir = (options.bag_dir or Path("bags") / stamp) if options.record else None
    params_path = write_params_file(run_dir / "params.yaml", build_params(options, run_dir, bag_dir))
    lease: DomainLease | None = None
    if options.domain_id is not None:
        domain = options.domain_id
    elif os.environ.get("ROS_DOMAIN_ID"):
        domain = int(os.environ["ROS_DOMAIN_ID"])
    else:
        lease = lease_domain()
        domain = lease.domain_id
    env = local_ros_env(domain, force=options.domain_id is not None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    monitor: _Monitor | None = None
    begin = time.monotonic()
    completed = False
    failure = ""
    last_print = 0.0
    cpu: dict[str, float] = {}
    group = ProcessGroup(env, run_dir)
    try:
        monitor = _Monitor(domain, options.namespace)
        processes = process_set(
            simulator=options.simulator,
            record=options.record,
            layout=options.layout,
            mode=options.mode,
            recorder_process=options.recorder_process,
            ros2_control=None if options.ros2_control is None else options.ros2_control.resolve(),
        )
        # The process that owns time: its exit ends a lockstep run.
        timekeeper = next((p.name for p in processes if SIMULATOR in p.nodes), None)
        if options.urdf is not None:
            # First, as robot_state_publisher would be: the controller takes the URDF from its topic.
            urdf = ["-p", f"urdf_file:={options.urdf.resolve()}"]
            group.start(URDF_PUBLISHER, ros_argv(URDF_PUBLISHER, extra=urdf, namespace=options.namespace))
        for proc in processes:
            argv = ros_argv(proc.executable, [params_path], args=proc.args, namespace=options.namespace)
            group.start(proc.name, argv)
        if options.mode == "realtime":
            # Wall time counts from the first tick with good data (start-up and imports excluded).
            start_limit = time.monotonic() + STARTUP_TIMEOUT_S
            while time.monotonic() < start_limit and not _tracking(monitor.statuses):
                monitor.spin_for(0.1)
                if any(not p.running() for p in group.processes.values()):
                    break
        begin = time.monotonic()
        cpu_start = {name: _cpu_seconds(proc.pid) for name, proc in group.processes.items()}
        limit = options.wall_timeout or (
            STARTUP_TIMEOUT_S + 30.0 * options.duration if options.mode == "lockstep" else options.duration
        )
        watched = list(group.processes)
        while (elapsed := time.monotonic() - begin) < limit:
            monitor.spin_for(0.1)
            exited = [name for name in watched if not group[name].running()]
            if exited:
                # A lockstep run ends with its timekeeper's clean exit; any other exit is a failure.
                clean = group[exited[0]].popen.returncode == 0
                completed = options.mode == "lockstep" and exited == [timekeeper] and clean
                if not completed:
                    print(f"[{PROG}] {', '.join(exited)} exited early; see {run_dir}", file=sys.stderr)
                    for name in exited:
                        for line in _log_tail(group[name].log_text()):
                            print(f"[{PROG}]   {name}: {line}", file=sys.stderr)
                    reason = _reason(group[exited[0]].log_text(), exited[0])
                    failure = reason if reason.startswith(f"{exited[0]}: ") else f"{exited[0]}: {reason}"
                break
            if options.progress and elapsed - last_print >= 1.0:
                last_print = elapsed
                print(_progress_line(options.mode, monitor.statuses, elapsed, options.duration), flush=True)
        else:
            completed = options.mode == "realtime"
            if not completed:
                print(f"[{PROG}] lockstep run did not finish within {limit:g} s wall", file=sys.stderr)
        monitor.spin_for(0.2)
        cpu = {
            name: _cpu_seconds(proc.pid) - cpu_start.get(name, math.nan)
            for name, proc in group.processes.items()
        }
        plant = monitor.statuses.get(diag.PLANT_STATUS)
        plant_cpu = plant.number(diag.KEY_PROCESS_CPU) if plant is not None else None
        if timekeeper in cpu and math.isnan(cpu[timekeeper]) and plant_cpu is not None:
            # Lockstep: the simulator has exited (its /proc entry is gone); its last report has its CPU.
            cpu[timekeeper] = plant_cpu - cpu_start.get(timekeeper, math.nan)
    finally:
        # A second Ctrl-C or SIGTERM must not cut the stop short: they are held until it is done.
        held = _hold_stop_signals()
        wall = time.monotonic() - begin
        # The loop nodes first; the recorder only once they exited (their last messages acknowledged).
        end = time.monotonic() + STOP_TIMEOUT_S
        loop = [
            n for n in (SIMULATOR.name, REFERENCE.name, CONTROLLER.name, CONTAINER) if n in group.processes
        ]
        for name in loop:
            group[name].interrupt()
        for name in loop:
            group[name].stop(max(0.0, end - time.monotonic()))
        codes = group.stop_all(order=[*loop, RECORDER.name])
        statuses = dict(monitor.statuses) if monitor is not None else {}
        history = list(monitor.controller_history) if monitor is not None else []
        if monitor is not None:
            monitor.close()
        if lease is not None:
            lease.close()
        for sig, handler in held.items():
            signal.signal(sig, handler)
    return RunResult(
        run_dir,
        bag_dir,
        run_dir / CONTROLLER_LOG,
        codes,
        wall,
        statuses,
        completed,
        domain,
        history,
        cpu,
        failure,
    )


CONTROLLER_LOG, METRICS_FILE, REPORT_DIR = "controller.csv", "metrics.json", "report"
"""In the run folder: the controller's per-tick log, the metrics from it (no bag report), the report."""
RUN_OUTPUTS = (CONTROLLER_LOG, METRICS_FILE, REPORT_DIR)
"""What a run writes into its run folder besides the node logs and params.yaml (which it rewrites)."""


def _clear_outputs(run_dir: Path) -> None:
    """Remove an earlier run's outputs from a reused run folder: a run whose controller never started
    must not be reported from the previous run's controller.csv."""
    stale = [run_dir / name for name in RUN_OUTPUTS if (run_dir / name).exists()]
    for path in stale:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()
    if stale:
        names = ", ".join(path.name for path in stale)
        print(f"[{PROG}] run folder {run_dir} reused: the earlier run's {names} removed")


def _tracking(statuses: dict[str, diag.StatusReport]) -> bool:
    controller = statuses.get(diag.CONTROLLER_STATUS)
    return controller is not None and controller.level == diag.OK


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a live process (from /proc; NaN when unavailable)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8").rsplit(")", 1)[1].split()
    except OSError:
        return math.nan
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def log_metrics(log_path: Path, u_max: float, t_start: float = METRICS_START) -> dict[str, float]:
    """Tracking metrics of a controller log (time taken from its first tick)."""
    data = np.genfromtxt(log_path, delimiter=",", names=True)
    if data.size < 2:
        raise ValueError(f"{log_path}: fewer than two ticks logged")
    # Time from the first tick that ran the law (real time: the safe ticks before the data arrived
    # are not part of the run; lockstep: the first tick).
    engaged = np.flatnonzero(data["ok"] > 0)
    t = data["t"] - data["t"][engaged[0] if engaged.size else 0]
    period = float(np.median(np.diff(t)))
    valid = np.isfinite(data["x1"]) & np.isfinite(data["r"])
    return tracking_metrics(
        t[valid], data["r"][valid], data["x1"][valid], data["u"][valid], period, u_max=u_max, t_start=t_start
    )


def _u_max(statuses: dict[str, diag.StatusReport]) -> float:
    controller = statuses.get(diag.CONTROLLER_STATUS)
    value = controller.number("u_max") if controller else None
    return value if value is not None else math.inf


def _format_metrics(metrics: dict[str, float]) -> str:
    return (
        f"rms error {metrics['rms_error_m'] * 1e3:.3f} mm, max error {metrics['max_error_m'] * 1e3:.3f} mm, "
        f"u_peak {metrics['u_peak']:.3g}, saturated {metrics['saturated_fraction'] * 100:.1f} %, "
        f"control variation {metrics['control_variation']:.3g} 1/s (t >= {METRICS_START:g} s)"
    )


def _bag_report(bag: Path, out: Path) -> bool:
    """Run ``eh-bag report BAG --out DIR``; True when it succeeded (its output is shown)."""
    try:
        command = [executable("eh-bag"), "report", str(bag), "--out", str(out)]
    except FileNotFoundError:
        return False
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        print(f"[{PROG}] eh-bag report failed: {(done.stderr or done.stdout).strip()[:300]}", file=sys.stderr)
        return False
    print(done.stdout.rstrip())
    return True


KEY_FAULTS_TOTAL = "faults_total"
"""The controller's watchdog faults (running -> safe command) since start, on its /diagnostics."""


def _counters_note(values: dict[str, str], mode: str) -> str:
    """What the controller's counters count, and which of them says whether the run was good."""
    try:
        share = f", {int(values[diag.KEY_MISSED_TOTAL]) / int(values[diag.KEY_TICKS_TOTAL]) * 100:.2g} % here"
    except (KeyError, ValueError, ZeroDivisionError):
        share = ""
    missed = (
        "0 in lockstep, which has no deadlines"
        if mode == "lockstep"
        else "ticks that started over 1.5 periods after the one before or computed for over a period"
        f"{share}: this host's scheduling, which the watchdog tolerates, not a fault"
    )
    return (
        f"({diag.KEY_MISSED_TOTAL}: {missed}; {diag.KEY_SAFE_TICKS_TOTAL}: ticks on the safe command, "
        f"the wait for the first data included; {diag.KEY_REJECTED_TOTAL}: input messages the contract's "
        f"checks refused. Whether the run was good: {KEY_FAULTS_TOTAL} (0: the watchdog never stopped "
        "the law) and the tracking error below)"
    )


def summarise(result: RunResult, duration: float, mode: str) -> int:
    """Print how the run went and its metrics; exit status 0 when it completed with metrics."""
    controller = result.statuses.get(diag.CONTROLLER_STATUS)
    plant = result.statuses.get(diag.PLANT_STATUS)
    print(f"[{PROG}] run folder {result.run_dir} (node logs, params.yaml, controller.csv)")
    print(f"[{PROG}] exit codes: " + ", ".join(f"{n}={c}" for n, c in result.exit_codes.items()))
    if mode == "lockstep":
        sim = plant.number("sim_time_s") if plant else None
        sim = duration if result.completed else (sim or 0.0)
        print(
            f"[{PROG}] lockstep: {sim:g} s simulated in {result.wall_time:.1f} s wall "
            f"({sim / result.wall_time:.2f} sim s per wall s, start-up included)"
        )
    if controller is not None:
        values = controller.values
        keys = (
            diag.KEY_TICKS_TOTAL,
            diag.KEY_MISSED_TOTAL,
            diag.KEY_SAFE_TICKS_TOTAL,
            diag.KEY_REJECTED_TOTAL,
            KEY_FAULTS_TOTAL,
        )
        print(f"[{PROG}] controller: " + ", ".join(f"{k}={values.get(k, '?')}" for k in keys))
        print(f"[{PROG}]   {_counters_note(values, mode)}")
    if result.cpu_seconds and result.wall_time > 0:
        usage = ", ".join(
            f"{n} {c / result.wall_time * 100:.0f} %"
            for n, c in result.cpu_seconds.items()
            if math.isfinite(c)
        )
        if usage:
            print(f"[{PROG}] CPU over the run (100 % = one core): {usage}")
    code = 0 if result.completed else 1
    reported = False
    bag = result.bag_dir if result.bag_dir is not None and result.bag_dir.exists() else None
    if bag is not None and result.failure and _holds_no_messages(bag):
        # A run that failed at start: its bag is a footer and nothing else, which every eh-bag command
        # refuses; kept, each failed try would leave one more under bags/. The node logs stay.
        shutil.rmtree(bag)
        print(f"[{PROG}] bag {bag} removed: it holds no messages (the run failed at start)")
        bag = None
    if bag is not None:
        print(f"[{PROG}] bag {bag}")
        figures = result.run_dir / REPORT_DIR
        reported = _bag_report(bag, figures)
        if reported:
            print(f"[{PROG}] report and figures in {figures}")
    if not reported and not (result.failure and not result.controller_log.exists()):
        try:
            metrics = log_metrics(result.controller_log, _u_max(result.statuses))
        except (OSError, ValueError) as err:
            print(f"[{PROG}] no metrics: {err}", file=sys.stderr)
            code = 1
        else:
            print(f"[{PROG}] tracking (controller log {result.controller_log}): {_format_metrics(metrics)}")
            text = json.dumps(metrics, indent=2) + "\n"
            (result.run_dir / METRICS_FILE).write_text(text, encoding="utf-8")
    if result.failure:
        # The reason last, where the user looks (after everything on stdout).
        sys.stdout.flush()
        print(f"{PROG}: error: {result.failure}", file=sys.stderr)
        return 1
    return code


def _holds_no_messages(bag: Path) -> bool:
    """True when the bag's metadata says it holds no messages (a recorder that stopped before any)."""
    from eh_bag.storage import BagError, read_metadata  # noqa: PLC0415 - only for a failed run

    try:
        return read_metadata(bag).get("message_count") == 0
    except BagError:
        return False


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


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Run the EH loop as separate ROS 2 processes: reference, controller, simulator, recorder",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser, duration: float, mode: str) -> None:
        p.add_argument("--mode", choices=MODES, default=mode, help=f"time mode (default {mode})")
        p.add_argument(
            "--duration",
            type=float,
            default=duration,
            help=f"[s] sim (lockstep) or wall (realtime) time (default {duration:g})",
        )
        p.add_argument(
            "--record", action=argparse.BooleanOptionalAction, default=True, help="record a bag (default on)"
        )
        p.add_argument("--controller", help="controller kind (default: the preset's)")
        p.add_argument("--preset", help="controller preset (default: the kind's default)")
        p.add_argument(
            "--overrides", default="", help="controller overrides, a YAML mapping: '{u_max: 0.008}'"
        )
        p.add_argument(
            "--reference",
            help="reference profile (chen, hold, step, sine, multisine, excitation: the identification run "
            "of docs/identification.md)",
        )
        p.add_argument("--params-file", type=Path, help="ROS params file replacing config/<mode>.yaml")
        p.add_argument("--run-dir", type=Path, help="folder for logs (default out/runs/<date-time>)")
        p.add_argument("--bag", type=Path, help="bag folder (default bags/<date-time>; must not exist)")
        p.add_argument("--quiet", action="store_true", help="no progress lines")
        p.add_argument(
            "--layout",
            choices=LAYOUTS,
            default="composed",
            help="composed (default): the loop's nodes in one container process, with the simulator in "
            "a fixed read-update-write order each period; processes: every node a process of its own",
        )
        p.add_argument(
            "--urdf",
            type=Path,
            help="URDF of the rig: published on robot_description for the controller's limits, and the "
            "simulator's end stops (default: the joint_limits parameters, the paper's cylinder)",
        )
        p.add_argument(
            "--namespace",
            default=topics.DEFAULT_NAMESPACE,
            help=f"namespace of the loop's topics, pushed on every node (default {topics.DEFAULT_NAMESPACE})",
        )
        p.add_argument(
            "--param",
            action="append",
            default=[],
            metavar="NODE.NAME=VALUE",
            help="set one node parameter (YAML value), e.g. controller_node.stale_timeout_s=0.01",
        )

    run = sub.add_parser("run", help="run the loop")
    common(run, 10.0, "lockstep")
    run.add_argument(
        "--no-sim", dest="simulator", action="store_false", help="leave the simulator out (hardware driver)"
    )
    run.add_argument(
        "--ros2-control",
        type=Path,
        metavar="FILE",
        help="the plant is a rig that runs ros2_control (joint_state_broadcaster, forward_command_controller "
        "or a JointState command topic), mapped by the YAML FILE (docs/driver-guide.md); with --mode "
        "realtime --no-sim",
    )
    demo = sub.add_parser("demo", help="lockstep run of 10 s sim time, recorded, with its metrics")
    common(demo, 10.0, "lockstep")
    nodes = sub.add_parser(
        "nodes", help="print the processes a run starts (package executable [arguments]: the nodes in it)"
    )
    nodes.add_argument("--no-sim", dest="simulator", action="store_false")
    nodes.add_argument("--no-record", dest="record", action="store_false")
    nodes.add_argument("--layout", choices=LAYOUTS, default="composed")
    nodes.add_argument("--mode", choices=MODES, default="lockstep")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``eh-bringup``."""
    args = build_parser().parse_args(argv)
    if args.command == "nodes":
        for proc in process_set(
            simulator=args.simulator, record=args.record, layout=args.layout, mode=args.mode
        ):
            print(
                " ".join([proc.package, proc.executable, *proc.args])
                + ": "
                + ", ".join(n.name for n in proc.nodes)
            )
        return 0
    try:
        node_params = parse_param_assignments(args.param)
    except ParameterError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    options = RunOptions(
        node_params=node_params,
        mode=args.mode,
        duration=args.duration,
        record=args.record,
        simulator=getattr(args, "simulator", True),
        controller=args.controller,
        preset=args.preset,
        overrides=args.overrides,
        reference=args.reference,
        params_file=args.params_file,
        run_dir=args.run_dir,
        bag_dir=args.bag,
        progress=not args.quiet,
        layout=args.layout,
        namespace=args.namespace,
        urdf=args.urdf,
        ros2_control=getattr(args, "ros2_control", None),
    )
    try:
        check_params(options)  # before anything starts (run_stack checks again, for its other callers)
    except (ParameterError, FileNotFoundError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(
        f"[{PROG}] {args.command}: {options.mode}, {options.duration:g} s, "
        f"record={'on' if options.record else 'off'}, simulator={'on' if options.simulator else 'off'}",
        flush=True,
    )
    _RECEIVED.clear()
    previous = {sig: signal.signal(sig, _stop_on_signal) for sig in STOP_SIGNALS}
    try:
        result = run_stack(options)
    except (ParameterError, FileNotFoundError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, RuntimeError) as err:
        if isinstance(err, RuntimeError) and not _RECEIVED:
            raise
        # A stop signal whose Interrupted rclpy's C++ layer turned into a RuntimeError (pybind11's
        # "Unable to convert call argument" when it came inside a take): the signal all the same.
        signum = err.signum if isinstance(err, Interrupted) else (_RECEIVED or [signal.SIGINT])[-1]
        name = signal.Signals(signum).name
        print(f"{PROG}: {name}: every node stopped; exit status {128 + signum}", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return summarise(result, options.duration, options.mode)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Each stops a run the way Ctrl-C does: SIGTERM (systemd, docker, kill), SIGHUP (a dropped terminal)."""


class Interrupted(KeyboardInterrupt):
    """A stop signal, raised where the run is (the stop path of run_stack then runs)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _hold_stop_signals() -> dict[int, Any]:
    """Ignore the stop signals (main thread only); the previous handlers, to restore."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}


_RECEIVED: list[int] = []
"""The stop signals received by this run of :func:`main` (the last one names the exit status)."""


def _stop_on_signal(signum: int, _frame: object) -> None:
    # Further stop signals wait until the processes are stopped (run_stack's finally defers them).
    _RECEIVED.append(signum)
    raise Interrupted(signum)


if __name__ == "__main__":
    sys.exit(main())
