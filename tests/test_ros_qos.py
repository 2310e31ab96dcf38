"""QoS of the controller's sensor subscriptions (issue 14, item 8).

In real time the controller subscribes to the sensor topics best effort, so
a driver publishing them with SensorDataQoS (best effort) is heard: the
controller tracks on its samples and answers them with their stamps. In
lockstep the subscriptions stay reliable (checked on the graph).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from conftest import RosProbe, wait_until  # type: ignore[import-not-found]
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure, JointState

from eh_bringup.bringup import CONTROLLER, REFERENCE, RunOptions, build_params
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _statuses(received: Any, since: float = 0.0) -> list[diag.StatusReport]:
    return [
        s
        for msg in received.since(since)
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS
    ]


def _start(group: ProcessGroup, tmp_path: Path, mode: str, nodes: tuple[Any, ...]) -> None:
    params = build_params(
        RunOptions(
            mode=mode,
            record=False,
            node_params={CONTROLLER.name: {"stale_timeout_s": 0.2, "fifo_priority": 0}},
        ),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in nodes:
        group.start(node.name, ros_argv(node.executable, [path]))


def _reliability(probe: RosProbe, topic: str, node_name: str, timeout: float = 90.0) -> list[Any]:
    """Reliability policies of ``node_name``'s subscriptions to ``topic`` (waits until it has one)."""
    found: list[Any] = []

    def seen() -> bool:
        infos = probe.node.get_subscriptions_info_by_topic(topic)
        found[:] = [i.qos_profile.reliability for i in infos if i.node_name == node_name]
        return bool(found)

    assert wait_until(seen, timeout), f"{node_name} has no subscription to {topic}"
    return found


def test_realtime_controller_hears_a_best_effort_driver(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    # The reference node engages from the driver's (best-effort) piston samples too.
    _start(ros_processes, tmp_path, "realtime", (CONTROLLER, REFERENCE))
    best_effort = qos_profile_sensor_data
    assert best_effort.reliability == ReliabilityPolicy.BEST_EFFORT
    piston = ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), best_effort)
    pressure = ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), best_effort)
    spool = ros_probe.publisher(JointState, topics.SPOOL.resolve(), best_effort)
    for topic in (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL):
        policies = _reliability(ros_probe, topic.resolve(), "controller_node")
        assert policies == [ReliabilityPolicy.BEST_EFFORT], (topic.name, policies)

    def tracking() -> bool:
        recent = _statuses(status, time.monotonic() - 0.5)
        return bool(recent) and recent[-1].level == diag.OK

    def drive(seconds: float, until: Any = None) -> list[float]:
        sent: list[float] = []
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until is not None and until()):
            stamp = time.time_ns() * 1e-9
            piston.publish(conv.piston_msg(conv.PistonSample(stamp, 0.0, 0.0)))
            pressure.publish(conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5)))
            spool.publish(conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0)))
            sent.append(stamp)
            time.sleep(0.005)
        return sent

    drive(60.0, tracking)
    assert tracking(), [s.message for s in _statuses(status)[-5:]]
    start = time.monotonic()
    sent = drive(1.5)
    assert tracking(), [s.message for s in _statuses(status)[-5:]]
    answered = {round(conv.stamp_to_seconds(m.header.stamp) * 1e6) for m in commands.since(start)}
    matched = answered & {round(s * 1e6) for s in sent}
    print(f"best-effort driver: {len(sent)} samples sent in 1.5 s, {len(matched)} answered with their stamp")
    assert len(matched) > 0.5 * len(sent)


def test_lockstep_controller_subscribes_reliable(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    _start(ros_processes, tmp_path, "lockstep", (CONTROLLER,))
    for topic in (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL, topics.REFERENCE):
        policies = _reliability(ros_probe, topic.resolve(), "controller_node")
        assert policies == [ReliabilityPolicy.RELIABLE], (topic.name, policies)
