"""What a run starts: the loop's nodes, the layouts that place them in processes, the processes in order."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from eh_bringup.bringup.errors import ParameterError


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


LAYOUTS = ("composed", "driver", "processes")
"""composed (the default): the loop's nodes in one container process (with the simulator, in the
ordered cycle); the recorder in it too when it hosts the simulator, beside it when the plant is a
driver elsewhere (see process_set).
driver (real time): reference and controller in the container, the simulator in a process of its own
as the stand-in for a hardware driver (read-update-write: each command acts from the next period
boundary). processes: every node a process of its own."""
CONTAINER = "container"
"""Process name (log file, exit code) and console script of the container."""
URDF_PUBLISHER = "robot_description_publisher"
"""Process name and console script of the URDF publisher (``--urdf``)."""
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
