"""The clocks: the steady (monotonic) one for deadlines and timers, ROS time for stamps."""

from __future__ import annotations

import time

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node


def steady_clock() -> Clock:
    """A ROS clock on the steady (monotonic) time base, for timers immune to system-time jumps."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def steady_now() -> float:
    """Steady-clock time [s]; the same base (CLOCK_MONOTONIC) as :func:`steady_clock`.

    For deadlines, periods and ages only: it is never a message stamp (stamps are ROS time,
    :func:`ros_now`).
    """
    return time.monotonic_ns() * 1e-9


def ros_now(node: Node) -> float:
    """The node's ROS time [s] (``node.get_clock().now()``: the system clock, or /clock with
    ``use_sim_time``): what a stamp carries."""
    return node.get_clock().now().nanoseconds * 1e-9


__all__ = ["ros_now", "steady_clock", "steady_now"]
