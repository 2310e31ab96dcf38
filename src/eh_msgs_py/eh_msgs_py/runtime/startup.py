"""A node process's start: ``rclpy.init`` with the project's signal handling, the node built and checked,
then configured and activated."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
import rclpy.utilities
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from eh_msgs_py.params import ParameterError, check_known_parameters
from eh_msgs_py.runtime.environment import dds_profile_env
from eh_msgs_py.runtime.heap import freeze_heap
from eh_msgs_py.runtime.signals import install_shutdown_signals

NodeT = TypeVar("NodeT", bound=Node)


def check_parameter_overrides(node: Node) -> None:
    """ParameterError naming node and parameter for every override the node has not declared.

    The overrides are what ``--ros-args --params-file F`` / ``-p`` gave this
    node (its own section, ``/**``, and global ``-p``); rclpy ignores the
    ones the node never declares. Call after every declaration (a lifecycle
    node that declares in ``on_configure`` calls it there); ``use_sim_time``
    and ``qos_overrides.*`` are always accepted.
    """
    overrides = getattr(node, "_parameter_overrides", {})  # rclpy has no public accessor
    declared = node.list_parameters([], 0).names
    check_known_parameters(node.get_name(), overrides, declared)


def init_ros(program: str, args: Sequence[str], **options: Any) -> None:
    """``rclpy.init(args, **options)``; a command line rcl cannot parse (``-p name:={bad``, ``-r
    __ns:=relative``) is a user error: one line ``program: reason`` on stderr and exit status 2."""
    try:
        rclpy.init(args=list(args), **options)
    except RuntimeError as err:  # rclpy's RCLError
        text = str(err)
        if "parse" not in text:
            raise
        print(f"{program}: {rcl_error_text(err)}", file=sys.stderr)
        sys.exit(2)


def rcl_error_text(err: Exception) -> str:
    """An rcl error in one line, without where in rcl's C sources it was raised."""
    text = re.sub(r",? at /\S+:\d+", "", " ".join(str(err).split()))
    for prefix in ("failed to initialize rcl: ", "Failed to parse ROS arguments: "):
        text = text.removeprefix(prefix)
    return text


def start_node(factory: Callable[[], NodeT], program: str, args: Sequence[str] | None = None) -> NodeT:
    """rclpy.init with the project's signal handling, then construct the node.

    rclpy's own SIGINT handler is off: SIGINT/SIGTERM only set
    :data:`SHUTDOWN`, so shutdown happens after the last callback instead of
    under it. A :class:`ParameterError` from the node's parameters, a value
    rclpy refuses at declaration (outside the declared range, wrong type),
    or a parameter given for the node that it does not declare
    (:func:`check_parameter_overrides`) is a user error: one line
    ``program: reason`` on stderr and exit status 2.

    The project's Fast DDS profile goes into ``os.environ`` first (unless one
    is named there already, :func:`eh_msgs_py.runtime.environment.dds_profile_env`), so a
    node started by ``ros2 run`` gets it too.
    """
    dds_profile_env(os.environ)
    init_ros(program, args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    install_shutdown_signals()
    node: NodeT | None = None
    try:
        node = factory()
        check_parameter_overrides(node)
        freeze_heap()
        return node
    except (ParameterError, ParameterException) as err:
        # ParameterException: rclpy refused a value at declaration (out of range, wrong type).
        print(f"{program}: {' '.join(str(err).split())}", file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.utilities.try_shutdown()
        sys.exit(2)


def bring_up(node: Any) -> bool:
    """Configure and activate a lifecycle node (``trigger_configure``, ``trigger_activate``), as the
    console scripts do unless ``autostart`` is false; False (logged) when a transition failed."""
    from rclpy.lifecycle import TransitionCallbackReturn  # noqa: PLC0415

    for name in ("configure", "activate"):
        if getattr(node, f"trigger_{name}")() != TransitionCallbackReturn.SUCCESS:
            node.get_logger().error(f"{name} failed")
            return False
    return True


__all__ = ["bring_up", "check_parameter_overrides", "init_ros", "rcl_error_text", "start_node"]
