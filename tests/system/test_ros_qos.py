"""QoS of the controller's and the recorder's sensor subscriptions (issue 14, item 8).

In real time the controller subscribes to the sensor topics best effort, so
a driver publishing them with SensorDataQoS (best effort) is heard: the
controller tracks on its samples and answers them with their stamps. The
recorder follows the same rule: in real time it records a SensorDataQoS
driver's sensor topics. In lockstep the subscriptions of both stay reliable
(checked on the graph).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, wait_until
from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability
from sensor_msgs.msg import FluidPressure, JointState

from eh_bringup.bringup import CONTROLLER, RECORDER, REFERENCE, RunOptions, build_params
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
            # The test's driver publishes a constant position while the valve is open, which the
            # frozen-sensor check rightly faults (tests/system/test_ros_estop.py tests it): off here.
            node_params={
                CONTROLLER.name: {
                    "stale_timeout_s": 0.2,
                    "fifo_priority": 0,
                    "plausibility.frozen_time_s": 0.0,
                }
            },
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

    publishers = (piston, pressure, spool)
    _drive(publishers, 60.0, 0.0, tracking)
    assert tracking(), [s.message for s in _statuses(status)[-5:]]
    start = time.monotonic()
    sent = _drive(publishers, 1.5, 0.0)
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


def _drive(
    publishers: tuple[Any, Any, Any], seconds: float, position: float, until: Any = None
) -> list[float]:
    """A stand-in driver at about 200 Hz on (piston, pressure, spool) publishers, the piston at
    ``position`` [m], for ``seconds`` or until ``until()``; the stamps sent [s] (system time)."""
    piston, pressure, spool = publishers
    sent: list[float] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end and not (until is not None and until()):
        stamp = time.time_ns() * 1e-9
        piston.publish(conv.piston_msg(conv.PistonSample(stamp, position, 0.0)))
        pressure.publish(conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5)))
        spool.publish(conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0)))
        sent.append(stamp)
        time.sleep(0.005)
    return sent


def _start_recorder(group: ProcessGroup, tmp_path: Path, mode: str, bag: Path) -> Any:
    """The recorder with the parameters eh-bringup gives it in ``mode`` (use_sim_time, record_clock)."""
    params = build_params(RunOptions(mode=mode), tmp_path, bag)
    assert params[RECORDER.name]["use_sim_time"] is (mode == "lockstep")
    path = write_params_file(tmp_path / "params.yaml", {RECORDER.name: params[RECORDER.name]})
    return group.start(RECORDER.name, ros_argv(RECORDER.executable, [path]))


def test_realtime_recorder_records_a_best_effort_driver(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    bag = tmp_path / "bag"
    recorder = _start_recorder(ros_processes, tmp_path, "realtime", bag)
    sensors = (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL)
    for topic in sensors:
        policies = _reliability(ros_probe, topic.resolve(), RECORDER.name)
        assert policies == [ReliabilityPolicy.BEST_EFFORT], (topic.name, policies)
    piston = ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), qos_profile_sensor_data)
    pressure = ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), qos_profile_sensor_data)
    spool = ros_probe.publisher(JointState, topics.SPOOL.resolve(), qos_profile_sensor_data)
    # A best-effort writer matches only a best-effort reader: matched means the recorder hears it.
    publishers = (piston, pressure, spool)
    assert wait_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers), 30.0)
    sent = _drive(publishers, 1.5, 0.001)
    time.sleep(0.3)  # the last samples reach the recorder before SIGINT
    assert recorder.stop() == 0, recorder.log_text()

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        offered = {
            c.topic: [q.reliability for q in c.ext.offered_qos_profiles]  # type: ignore[union-attr]
            for c in reader.connections
        }
        decoded: list[Any] = [
            reader.deserialize(data, c.msgtype)
            for c, _, data in reader.messages()
            if c.topic == topics.JOINT_STATES.resolve()
        ]
    recorded = [conv.stamp_to_seconds(m.header.stamp) for m in decoded]
    print(f"best-effort driver: {len(sent)} samples sent in 1.5 s, recorded {counts}")
    for topic in sensors:
        assert counts.get(topic.resolve(), 0) > 0.9 * len(sent), (topic.name, counts)
        assert offered[topic.resolve()] == [QosReliability.BEST_EFFORT], offered
    # The driver's samples, each with its stamp (float seconds near 1.8e9 s: to the microsecond).
    assert all(min(abs(r - s) for s in sent) < 1e-6 for r in recorded)


def test_lockstep_recorder_subscribes_reliable(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    _start_recorder(ros_processes, tmp_path, "lockstep", tmp_path / "bag")
    for topic in (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL, topics.SERVOVALVE_COMMAND):
        policies = _reliability(ros_probe, topic.resolve(), RECORDER.name)
        assert policies == [ReliabilityPolicy.RELIABLE], (topic.name, policies)
