"""ControllerNode as the container's ``CycleController`` and ``HostedNode`` (eh_msgs_py.interfaces), on a
real rclpy node in this process: ``update`` returns the command it published (the one a DDS subscriber
gets), ``take_clock`` gives up the node's /clock subscription in lockstep and nothing in real time,
``final_report`` publishes the last /diagnostics report to a listener that matches late, ``finish``
writes the per-tick log.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.runtime.startup import bring_up
from eh_msgs_py.samples import ReferenceSample

pytestmark = pytest.mark.ros


@pytest.fixture
def ros(ros_domain: int, request: pytest.FixtureRequest) -> Iterator[list[str]]:
    """rclpy initialised with the test's parameters (``@pytest.mark.parametrize`` ``args``)."""
    import rclpy
    import rclpy.utilities

    args: list[str] = getattr(request, "param", [])
    rclpy.init(args=["--ros-args", *args], domain_id=ros_domain)
    try:
        yield args
    finally:
        rclpy.utilities.try_shutdown()


def _controller() -> Any:
    from eh_controller.node import ControllerNode

    node = ControllerNode(cycle=True)
    assert bring_up(node)
    return node


def _messages(stamp: float, x1: float = 0.0) -> tuple[Any, Any, Any, Any]:
    return (
        conv.reference_msg(ReferenceSample(stamp, 0.0, 0.0, 0.0, 0.0, 0.0)),
        conv.piston_msg(conv.PistonSample(stamp, x1, 0.0)),
        conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5)),
        conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0)),
    )


def _spin_until(node: Any, done: Any, timeout: float = 10.0) -> None:
    import rclpy

    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


@pytest.mark.parametrize("ros", [["-p", "mode:=lockstep", "-p", "use_sim_time:=true"]], indirect=True)
def test_update_returns_the_command_it_published(ros: list[str], tmp_path: Path) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    from eh_msgs_py import topics
    from eh_msgs_py.qos import CONTROL_QOS

    controller = _controller()
    listener = rclpy.create_node("listener")
    got: list[Any] = []
    listener.create_subscription(JointState, topics.SERVOVALVE_COMMAND.name, got.append, CONTROL_QOS)
    sunk: list[Any] = []
    controller.command_sink = sunk.append
    try:
        end = time.monotonic() + 10.0
        while controller._pub_cmd.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.01)
        returned = [controller.update(*_messages(1.0 + k * 1e-3, x1=1e-4 * k)) for k in range(5)]
        assert [c.stamp for c in returned] == pytest.approx([1.0 + k * 1e-3 for k in range(5)])
        assert returned == sunk  # what the container's command_sink got, in this call
        # The same sample again: not stepped twice (its command is sent again, none is returned).
        assert controller.update(*_messages(1.004, x1=4e-4)) is None
        _spin_until(listener, lambda: len(got) >= 6)
        assert [msg.effort[0] for msg in got[:5]] == [c.u for c in returned]
        assert got[5].effort[0] == returned[-1].u
    finally:
        controller.command_sink = None
        listener.destroy_node()
        controller.destroy_node()


@pytest.mark.parametrize(
    ("ros", "followed"),
    [(["-p", "mode:=lockstep", "-p", "use_sim_time:=true"], True), (["-p", "mode:=realtime"], False)],
    indirect=["ros"],
)
def test_take_clock_gives_up_the_clock_subscription_only_when_following_sim_time(
    ros: list[str], followed: bool
) -> None:
    from rclpy.clock import ROSClock

    controller = _controller()
    try:
        clock_subs = [s for s in controller.subscriptions if s.topic_name == "/clock"]
        assert len(clock_subs) == (1 if followed else 0)
        clock = controller.take_clock()
        if followed:
            assert isinstance(clock, ROSClock)
            assert clock is controller.get_clock()
            assert [s for s in controller.subscriptions if s.topic_name == "/clock"] == []
            # Again (rclpy's detach_node is idempotent): the same clock, still no /clock subscription.
            assert controller.take_clock() is clock
            assert [s for s in controller.subscriptions if s.topic_name == "/clock"] == []
        else:
            assert clock is None
    finally:
        controller.destroy_node()


@pytest.mark.parametrize("ros", [["-p", "mode:=realtime"]], indirect=True)
def test_final_report_waits_for_a_listener_and_publishes_the_last_report(ros: list[str]) -> None:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from eh_msgs_py.qos import DIAGNOSTICS_QOS

    controller = _controller()
    listener = rclpy.create_node("listener")
    got: list[Any] = []
    try:
        assert controller.failed is False
        assert controller.configure_error == ""
        listener.create_subscription(DiagnosticArray, "/diagnostics", got.append, DIAGNOSTICS_QOS)
        controller.final_report(10.0)  # the listener matches within this wait
        _spin_until(listener, lambda: bool(got))
        names = [status.name for status in diag.parse_diagnostics(got[-1])]
        assert names == [diag.status_name("controller_node", diag.CONTROLLER_TASK)]
    finally:
        listener.destroy_node()
        controller.destroy_node()


def test_finish_writes_the_per_tick_log(ros_domain: int, tmp_path: Path) -> None:
    import rclpy
    import rclpy.utilities

    from eh_controller.core.steplog import LOG_COLUMNS

    log = tmp_path / "out" / "controller.csv"
    args = ["--ros-args", "-p", "mode:=lockstep", "-p", "use_sim_time:=true", "-p", f"log_path:={log}"]
    rclpy.init(args=args, domain_id=ros_domain)
    try:
        controller = _controller()
        try:
            for k in range(3):
                controller.update(*_messages(2.0 + k * 1e-3))
        finally:
            controller.destroy_node()
        controller.finish()
    finally:
        rclpy.utilities.try_shutdown()
    rows = list(csv.reader(log.open(encoding="utf-8")))
    assert tuple(rows[0]) == LOG_COLUMNS
    assert [float(r[0]) for r in rows[1:]] == pytest.approx([2.0, 2.001, 2.002])
