"""Watching a run from the bring-up's process: the newest /diagnostics status per name, and progress lines."""

from __future__ import annotations

import os
import time
from typing import Any

from eh_bringup.bringup.options import PROG
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.runtime.environment import dds_profile_env


class Monitor:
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


def progress_line(mode: str, statuses: dict[str, diag.StatusReport], elapsed: float, duration: float) -> str:
    """One line of how far the run is: sim or wall time, and the controller's state."""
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


def tracking(statuses: dict[str, diag.StatusReport]) -> bool:
    """True when the controller reports OK: it runs the law on good data."""
    controller = statuses.get(diag.CONTROLLER_STATUS)
    return controller is not None and controller.level == diag.OK
