"""The checks before a run starts: every option, file, parameter and value as the nodes would take it."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from eh_bringup.bringup.errors import ParameterError
from eh_bringup.bringup.layout import CONTROLLER, RECORDER, REFERENCE, SIMULATOR
from eh_bringup.bringup.options import MODES, RunOptions, run_processes
from eh_bringup.bringup.params import build_params, load_params_file, preset_file
from eh_bringup.node_parameters import check_run_parameters, declared_parameters
from eh_bringup.run_check import PLACEHOLDER_DIR, check_duration, check_namespace, check_run_values
from eh_msgs_py.config import config_file
from eh_msgs_py.params import from_mapping, load_yaml
from eh_msgs_py.robot_description import JointLimits, parse_robot_description, read_robot_description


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
    started = {n.name for proc in run_processes(options) for n in proc.nodes}
    bag = PLACEHOLDER_DIR / "bag" if options.record else None
    check_run_values(options, lambda layer: build_params(layer, PLACEHOLDER_DIR, bag), label, started)
    # The reference's known bound against the soft limits, once every value is known to be good.
    check_envelope(options)


def check_options(options: RunOptions) -> None:
    """ParameterError (one line) for a mode, duration, layout or namespace a run cannot have."""
    if options.mode not in MODES:
        raise ParameterError(f"--mode {options.mode}: not accepted; accepted one of {', '.join(MODES)}")
    if options.mode == "lockstep" and not options.simulator:
        raise ParameterError("lockstep mode needs the simulator (it owns time); use --mode realtime")
    check_duration(options.duration)
    run_processes(options)  # the layout with the mode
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
