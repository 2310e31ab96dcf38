"""The controller node's stale recheck, on a real rclpy node in this process, fed through its callbacks.

Staleness in real time goes by arrival time on the steady clock, so the
test replaces the node's and its step core's steady clock (``steady_now`` of
``eh_controller.node`` and ``eh_controller.core.cycle``)
by one it sets; the samples carry ROS-time stamps.

A sample that has just turned stale is confirmed at the next check before
the safe command (``stale_recheck``): the first stale tick publishes
nothing and holds, fresh data by the next check clears it without a fault,
a second stale check in a row goes to the safe command, and with the
recheck off the first stale check does. The watchdog end to end (the
simulator killed, restarted) is in tests/system/test_ros_realtime.py.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import pytest
from rclpy.exceptions import InvalidHandle
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.runtime.startup import bring_up
from eh_msgs_py.samples import ReferenceSample

pytestmark = pytest.mark.ros

STALE = 0.01


class FakeSteady:
    """A steady clock the test sets [s]."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeSteady:
    import eh_controller.core.cycle
    import eh_controller.node

    fake = FakeSteady()
    monkeypatch.setattr(eh_controller.node, "steady_now", fake)
    monkeypatch.setattr(eh_controller.core.cycle, "steady_now", fake)
    return fake


@pytest.fixture
def node(ros_domain: int, clock: FakeSteady) -> Iterator[Any]:
    import rclpy
    import rclpy.utilities

    from eh_controller.node import ControllerNode

    args = ["--ros-args", "-p", "mode:=realtime", "-p", f"stale_timeout_s:={STALE}"]
    rclpy.init(args=args, domain_id=ros_domain)
    controller = ControllerNode()
    assert bring_up(controller)  # configure + activate (a lifecycle node)
    try:
        yield controller
    finally:
        controller.destroy_node()
        rclpy.utilities.try_shutdown()


def _feed(node: Any, clock: FakeSteady, at: float) -> None:
    """One complete sample (piston, pressure, spool, reference) arriving at steady time ``at``, stamped
    with the ROS time (the system clock), as raw CDR bytes."""
    clock.now = at
    stamp = time.time()
    node._on_reference(serialize_message(conv.reference_msg(ReferenceSample(stamp, 0.0, 0.0, 0.0, 0.0, 0.0))))
    node._on_piston(serialize_message(conv.piston_msg(conv.PistonSample(stamp, 0.0, 0.0))))
    node._on_pressure(serialize_message(conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5))))
    node._on_spool(serialize_message(conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0))))


def _status(node: Any, monkeypatch: pytest.MonkeyPatch) -> diag.StatusReport:
    """The controller's status in the /diagnostics message it would publish now."""
    sent: list[Any] = []
    with monkeypatch.context() as patch:
        patch.setattr(node._pub_diag, "publish", sent.append)
        node.publish_diagnostics()
    (status,) = diag.parse_diagnostics(sent[-1])
    return status


def _counts(node: Any, monkeypatch: pytest.MonkeyPatch) -> tuple[str, int, int, int, int]:
    """(state, faults, safe ticks, rechecks, cleared) as /diagnostics reports them."""
    status = _status(node, monkeypatch)
    return (
        node.core.watchdog.state,
        int(status.number("faults_total") or 0),
        int(status.number(diag.KEY_SAFE_TICKS_TOTAL) or 0),
        int(status.number(diag.KEY_STALE_RECHECKS_TOTAL) or 0),
        int(status.number(diag.KEY_STALE_CLEARED_TOTAL) or 0),
    )


def test_a_stale_sample_is_confirmed_once_before_the_safe_command(
    node: Any, clock: FakeSteady, monkeypatch: pytest.MonkeyPatch
) -> None:
    t0 = clock.now
    _feed(node, clock, t0)
    stamp0 = node.core.latch.piston.stamp
    node.control_step(t0 + 0.0005)
    assert _counts(node, monkeypatch) == ("running", 0, 0, 0, 0)

    # Stale at this check: held for one more check, nothing published, no fault.
    node.control_step(t0 + STALE + 0.001)
    assert _counts(node, monkeypatch) == ("running", 0, 0, 1, 0)
    assert node.core.last_command.stamp == stamp0

    # The fresh sample was waiting behind that tick: the next check finds it and carries on.
    _feed(node, clock, t0 + STALE + 0.0005)
    node.control_step(t0 + STALE + 0.002)
    assert _counts(node, monkeypatch) == ("running", 0, 0, 1, 1)
    # The command carries its measurement's (ROS-time) stamp.
    assert node.core.last_command.stamp == node.core.latch.piston.stamp > stamp0

    # Still stale at the next check too: the safe command, ERROR, one fault.
    t1 = t0 + STALE + 0.0005
    node.control_step(t1 + STALE + 0.001)
    node.control_step(t1 + STALE + 0.002)
    assert _counts(node, monkeypatch) == ("fault", 1, 1, 2, 1)
    assert node.core.last_command.u == 0.0
    assert _status(node, monkeypatch).level == diag.ERROR


def test_without_the_recheck_the_first_stale_check_is_a_fault(
    node: Any, clock: FakeSteady, monkeypatch: pytest.MonkeyPatch
) -> None:
    result = node.set_parameters([Parameter("stale_recheck", Parameter.Type.BOOL, False)])
    assert result[0].successful
    t0 = clock.now
    _feed(node, clock, t0)
    node.control_step(t0 + 0.0005)
    node.control_step(t0 + STALE + 0.001)
    assert _counts(node, monkeypatch) == ("fault", 1, 1, 0, 0)


def test_an_error_in_the_step_goes_to_the_safe_command(
    node: Any, clock: FakeSteady, monkeypatch: pytest.MonkeyPatch
) -> None:
    t0 = clock.now
    _feed(node, clock, t0)
    node.control_step(t0 + 0.0005)
    assert node.core.watchdog.state == "running"

    def broken(*_: Any) -> Any:
        raise RuntimeError("broken law")

    sent: list[Any] = []
    monkeypatch.setattr(node.core.law, "step", broken)
    monkeypatch.setattr(node._pub_cmd, "publish", sent.append)
    _feed(node, clock, t0 + 0.001)
    node.control_step(t0 + 0.0015)  # raises inside: logged, the safe command instead
    assert len(sent) == 1
    assert list(sent[0].effort) == [0.0]
    assert node.core.last_command.u == 0.0


def test_own_stall_after_s_keeps_a_stall_of_the_controller_itself_from_ageing_the_samples(
    node: Any, clock: FakeSteady, monkeypatch: pytest.MonkeyPatch
) -> None:
    result = node.set_parameters([Parameter("own_stall_after_s", Parameter.Type.DOUBLE, 0.002)])
    assert result[0].successful
    t0 = clock.now
    _feed(node, clock, t0)
    node.control_step(t0 + 0.0005)
    # The node itself held up for 29.5 ms: 27.5 ms of it not counted, the sample 2 ms old.
    node.control_step(t0 + 0.030)
    assert _counts(node, monkeypatch) == ("running", 0, 0, 0, 0)
    assert _status(node, monkeypatch).number("own_stall_total_s") == pytest.approx(0.0275)
    # Off (the node's default): the same stall is a stale sample.
    result = node.set_parameters([Parameter("own_stall_after_s", Parameter.Type.DOUBLE, 0.0)])
    assert result[0].successful
    t1 = t0 + 0.031
    _feed(node, clock, t1)
    node.control_step(t1 + 0.0005)
    node.control_step(t1 + 0.030)
    assert _counts(node, monkeypatch)[3] == 1  # deferred by the recheck: stale
    assert _status(node, monkeypatch).number("own_stall_total_s") == pytest.approx(0.0275)


def test_a_diagnostics_event_after_shutdown_does_nothing(node: Any, clock: FakeSteady) -> None:
    """A /diagnostics timer event queued before the shutdown transition destroyed the timer still runs:
    it must publish nothing and raise nothing (it raised InvalidHandle and ended the process)."""
    _feed(node, clock, clock.now)
    node.publish_diagnostics()  # configured and active: a report goes out
    publisher = node._pub_diag
    assert node.trigger_shutdown() is not None
    assert node._configured is False
    node.publish_diagnostics()  # the late timer event
    with pytest.raises(InvalidHandle, match="destruction was requested"):
        publisher.publish(diag.make_array(0.0, []))  # the publisher it would have used is gone


def test_the_cycle_handover_checks_the_stamps_against_one_clock_reading_a_period(
    node: Any, clock: FakeSteady, monkeypatch: pytest.MonkeyPatch
) -> None:
    """cycle_input (the container's period): the four messages checked against one ROS-time window, read
    once; a stamp from the future beyond max_stamp_lead_s is still rejected, one inside it accepted."""
    import eh_controller.node
    from eh_msgs_py.runtime.clocks import ros_now as real_now

    reads: list[float] = []

    def counted(n: Any) -> float:
        reads.append(real_now(n))
        return reads[-1]

    monkeypatch.setattr(eh_controller.node, "ros_now", counted)
    stamp = time.time()

    def period(piston_stamp: float) -> None:
        node.cycle_input(
            conv.reference_msg(ReferenceSample(stamp, 0.0, 0.0, 0.0, 0.0, 0.0)),
            conv.piston_msg(conv.PistonSample(piston_stamp, 0.0, 0.0)),
            conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5)),
            conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0)),
        )

    period(stamp)
    assert "joint_states" not in node.core.latch.invalid
    assert node.core.latch.piston.stamp == stamp
    assert len(reads) == 1, reads  # one window for the four messages (the step itself stamps by its sample)
    lead = float(node.get_parameter("max_stamp_lead_s").value)
    period(stamp + lead + 1.0)
    assert node.core.latch.invalid["joint_states"].reason == "future_stamp"
    assert node.core.latch.piston.stamp == stamp  # the rejected sample did not replace the last good one
    # Outside cycle_input every message reads the clock again.
    before = len(reads)
    _feed(node, clock, clock.now + 0.001)
    assert len(reads) - before == 4
