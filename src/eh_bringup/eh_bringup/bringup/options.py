"""What one run does (:class:`RunOptions`) and what it left behind (:class:`RunResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eh_bringup.bringup.layout import ProcessLaunch, process_set
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics

PROG = "eh-bringup"
MODES = topics.TIME_MODES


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


def cycle_composed(options: RunOptions) -> bool:
    """True when the run's simulator runs in the container's ordered cycle (no DDS between the loop's
    nodes: only the recorder subscribes to their topics)."""
    return options.layout == "composed" and options.simulator


def run_processes(options: RunOptions) -> tuple[ProcessLaunch, ...]:
    """The processes ``options`` start (:func:`~eh_bringup.layout.process_set`); ParameterError for a
    layout the mode cannot have."""
    return process_set(
        simulator=options.simulator,
        record=options.record,
        layout=options.layout,
        mode=options.mode,
        recorder_process=options.recorder_process,
    )
