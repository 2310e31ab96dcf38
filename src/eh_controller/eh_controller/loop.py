"""The controller's own deadline loop (``timing: loop``): ticks on absolute steady-clock deadlines."""

from __future__ import annotations

import time
from typing import Protocol

import rclpy.utilities
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

from eh_msgs_py import diagnostics as diag
from eh_msgs_py.runtime.signals import SHUTDOWN


class Ticked(Protocol):
    """What the loop drives (:class:`eh_controller.node.ControllerNode`)."""

    @property
    def period(self) -> float: ...

    @property
    def inputs_handled(self) -> int: ...

    @property
    def stats(self) -> diag.LoopStats: ...

    def realtime_tick(self) -> None: ...

    def after_tick(self) -> None: ...


def run_deadline_loop(node: Ticked, executor: Executor, busy_tail: float, poll: float = 0.0) -> None:
    """Tick ``node`` on absolute steady-clock deadlines, doing executor work in between.

    Until ``busy_tail`` [s] before the deadline the executor handles incoming
    messages: with ``poll`` > 0 by non-blocking ``spin_once(0)`` calls with
    ``time.sleep(poll)`` between them, else blocking in ``spin_once`` with a
    timeout. The blocking wait is cheaper, but its timeout overshoots (p50
    15-66 us, p99 0.3-0.5 ms, and beyond 0.4 ms in 0.5-1.7 % of the calls
    with a 1 kHz subscription, SCHED_FIFO or not: it sometimes returns only
    with the next message), which makes a tick late; sleeping 0.1 ms and
    polling returned within 58 us of its target in 99.9 % of the steps. The
    tail is a busy wait, which absorbs the wake-up latency of the OS. Right
    after the tick comes the /diagnostics report when due
    (``after_tick``): as a timer callback its 0.4 ms landed
    on about 1 % of the deadlines. A deadline missed by more than a period is
    skipped, not caught up (a burst of late commands is worse than one
    missing one).
    """
    period_ns = round(node.period * 1e9)
    tail_ns = round(busy_tail * 1e9)
    poll_ns = round(poll * 1e9)
    deadline = time.monotonic_ns() + period_ns
    assert isinstance(node, Node)  # an rclpy node that the executor spins
    executor.add_node(node)
    try:
        while rclpy.utilities.ok() and not SHUTDOWN.is_set():
            now = time.monotonic_ns()
            while now < deadline - tail_ns:
                if poll_ns:
                    # spin_once(0) takes at most one event: poll again at once while inputs come in.
                    handled = node.inputs_handled
                    executor.spin_once(timeout_sec=0.0)
                    now = time.monotonic_ns()
                    if node.inputs_handled == handled and now < deadline - tail_ns:
                        time.sleep(min(poll_ns, deadline - tail_ns - now) * 1e-9)
                else:
                    executor.spin_once(timeout_sec=(deadline - tail_ns - now) * 1e-9)
                now = time.monotonic_ns()
            while now < deadline:
                now = time.monotonic_ns()
            node.realtime_tick()
            node.after_tick()
            deadline += period_ns
            if now - deadline > period_ns:
                node.stats.restart_period()
                deadline = now + period_ns
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # The EventsExecutor raises a bare RuntimeError when SIGINT shut the context down mid-wait.
        if rclpy.utilities.ok():
            raise
    finally:
        executor.remove_node(node)
