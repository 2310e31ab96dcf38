"""The clocks: the steady (monotonic) one for deadlines and timers, ROS time for stamps."""

from __future__ import annotations

import time
from collections.abc import Callable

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


def steady_offset_ns(now_ns: Callable[[], int] = time.time_ns, tries: int = 5) -> int:
    """``now_ns()`` minus the steady clock [ns], read between two steady readings, the tightest of
    ``tries`` pairs: a stamp is a steady deadline plus this offset.

    One reading each, one after the other, is off by however long the thread was preempted between
    them: a CI host of 2026-12-21 gave a run's every stamp 40-70 us early (its recorded commands looked
    published a sub-step after they were applied). ``now_ns``: the ROS clock's
    (``lambda: node.get_clock().now().nanoseconds``) or the system clock's.
    """
    best_width, best = -1, 0
    for _ in range(max(tries, 1)):
        before = time.monotonic_ns()
        now = now_ns()
        after = time.monotonic_ns()
        if best_width < 0 or after - before < best_width:
            best_width, best = after - before, now - (before + after) // 2
    return best


__all__ = ["ros_now", "steady_clock", "steady_now", "steady_offset_ns"]
