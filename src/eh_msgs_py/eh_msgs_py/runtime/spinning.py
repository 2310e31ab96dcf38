"""How a node is spun: the executor its ``executor`` parameter names, and the loop until done or shutdown."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
import rclpy.utilities
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from eh_msgs_py.runtime.signals import SHUTDOWN

EXECUTORS = ("events", "single")
"""``events``: rclpy.experimental.EventsExecutor (the C++ event queue: far less Python work per callback);
``single``: SingleThreadedExecutor, rclpy's default."""


def make_executor(kind: str) -> Executor:
    """The executor named ``kind`` (one of EXECUTORS)."""
    if kind == "events":
        from rclpy.experimental.events_executor import (  # noqa: PLC0415 - experimental, load on demand
            EventsExecutor,
        )

        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    raise ValueError(f"executor: {kind!r} is not one of {', '.join(EXECUTORS)}")


def spin_until(node: Node, executor: Executor, done: Callable[[], bool], poll: float = 0.1) -> None:
    """Spin ``node`` until ``done()`` or shutdown (SIGINT); always destroys the node.

    Shuts the default context down when this call initialised nothing else.
    """
    executor.add_node(node)
    try:
        while rclpy.utilities.ok() and not done() and not SHUTDOWN.is_set():
            executor.spin_once(timeout_sec=poll)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        if rclpy.utilities.ok():
            rclpy.utilities.try_shutdown()


__all__ = ["EXECUTORS", "make_executor", "spin_until"]
