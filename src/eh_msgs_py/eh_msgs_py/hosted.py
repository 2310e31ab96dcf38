"""The shared implementation of :class:`eh_msgs_py.interfaces.HostedNode` for the stack's nodes.

:class:`HostedNodeMixin` gives a node (an rclpy ``Node``, listed before the mixin among its bases) the
parts of ``HostedNode`` that are the same for every node: the last /diagnostics report
(:func:`send_final_report`), ``finish`` (nothing) and ``take_clock`` (:func:`release_clock`). The node
says how its report goes out by overriding :meth:`HostedNodeMixin.diagnostics_channel`. The functions
are public for a node that cannot take the mixin as a base.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from rclpy.clock import Clock, ROSClock
from rclpy.duration import Duration

if TYPE_CHECKING:
    from rclpy.publisher import Publisher
    from rclpy.time_source import TimeSource

FINAL_REPORT_ACK_TIMEOUT_S = 0.5
"""How long a stopping node waits for its last /diagnostics report to be acknowledged [s]."""

DiagnosticsChannel = tuple["Publisher", Callable[[], None]]
"""A node's /diagnostics publisher and the function that publishes one report on it."""


def send_final_report(channel: DiagnosticsChannel | None, wait_for_listener_s: float) -> None:
    """One last /diagnostics report on ``channel``, acknowledged (bounded: at most
    :data:`FINAL_REPORT_ACK_TIMEOUT_S`); first wait up to ``wait_for_listener_s`` for a subscriber to have
    matched. ``channel`` None: the node has no report (nothing happens).

    A composed lockstep run of a second of sim time lasts a fraction of a second of wall time, and the
    reports on the nodes' timers may never reach a listener that matched late (the bringup's monitor
    got none in one loaded run); the last one, with the run's totals, must. Exceptions go to the caller.
    """
    if channel is None:
        return
    publisher, publish = channel
    end = time.monotonic() + wait_for_listener_s
    while wait_for_listener_s > 0 and publisher.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    publish()
    publisher.wait_for_all_acked(Duration(nanoseconds=round(FINAL_REPORT_ACK_TIMEOUT_S * 1e9)))


def release_clock(source: TimeSource, clock: Clock) -> Clock | None:
    """Lockstep in the container: ``clock`` (a node's ROS clock) stops following /clock: its
    TimeSource ``source`` lets go of the node (``detach_node``, which destroys its /clock
    subscription), the clock stays on sim time; the clock, for the cycle to set to each sample's stamp
    (``set_ros_time_override``, what the TimeSource's callback did). None when the clock does not follow
    sim time (``use_sim_time`` false): nothing changes.

    In the container every /clock the simulator publishes went to each follower (a delivery inside the
    participant, then a callback of the executor, which the cycle polls only every few periods, so
    their clocks lagged); /clock is still published, for other processes and the bag.
    """
    if not (isinstance(clock, ROSClock) and clock.ros_time_is_active):
        return None
    source.detach_node()
    return clock


class HostedNodeMixin:
    """``HostedNode``'s shared parts; a node's bases: ``(LifecycleNode, HostedNodeMixin)``."""

    failed: bool = False
    """HostedNode.failed (a node sets it on itself)."""
    configure_error: str = ""
    """HostedNode.configure_error (a node whose configure can fail sets it on itself)."""

    if TYPE_CHECKING:
        # Provided by rclpy's Node, the other base.
        _time_source: TimeSource

        def get_clock(self) -> Clock: ...

    def diagnostics_channel(self) -> DiagnosticsChannel | None:
        """The node's /diagnostics publisher and report (None: no report now, e.g. not configured)."""
        return None

    def final_report(self, wait_for_listener_s: float) -> None:
        """See :meth:`eh_msgs_py.interfaces.HostedNode.final_report` (:func:`send_final_report`)."""
        send_final_report(self.diagnostics_channel(), wait_for_listener_s)

    def finish(self) -> None:
        """No end-of-run work after the node is destroyed."""

    def take_clock(self) -> Clock | None:
        """See :meth:`eh_msgs_py.interfaces.HostedNode.take_clock` (:func:`release_clock`)."""
        return release_clock(self._time_source, self.get_clock())
