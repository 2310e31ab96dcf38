"""Stamps are ROS time in real time; the watchdog judges staleness by arrival (issue 14, item 1).

- A driver whose stamps step by +-5 s (emulating a step of the system
  clock between it and the controller) neither trips the controller's
  watchdog (no fault, every sample accepted, the commands carry the
  driver's stamps) nor blinds it: when that driver then falls silent with
  its stamps 5 s "ahead", the watchdog still goes to the safe command
  within its timeout, because it ages the samples by their arrival on the
  steady clock, not by their stamps.
- A real-time bag's stamps (every control topic and /diagnostics) lie
  within 1 s of their receive times.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, wait_until
from sensor_msgs.msg import FluidPressure, JointState

from eh_bag.bagread import load_run
from eh_bringup.bringup import CONTROLLER, RunOptions, build_params, run_stack
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS
from eh_msgs_py.samples import ReferenceSample

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STALE_TIMEOUT = 0.5
"""Loose, so that the test driver's scheduling on a loaded machine is not a fault."""
STEP_S = 5.0


def _statuses(received: Any, since: float = 0.0) -> list[diag.StatusReport]:
    return [
        s
        for msg in received.since(since)
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS
    ]


def _drive(publishers: tuple[Any, Any, Any, Any], seconds: float, offset_s: float) -> list[float]:
    """A driver at about 200 Hz: reference, piston, pressure and spool, all stamped with the system
    time plus ``offset_s``; the stamps sent [s]."""
    reference, piston, pressure, spool = publishers
    sent: list[float] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        stamp = time.time_ns() * 1e-9 + offset_s
        reference.publish(conv.reference_msg(ReferenceSample(stamp, 0.0, 0.0, 0.0, 0.0, 0.0)))
        piston.publish(conv.piston_msg(conv.PistonSample(stamp, 0.0, 0.0)))
        pressure.publish(conv.load_pressure_msg(conv.PressureSample(stamp, 1.0e5)))
        spool.publish(conv.spool_msg(conv.SpoolSample(stamp, 0.0, 0.0)))
        sent.append(stamp)
        time.sleep(0.005)
    return sent


def test_a_clock_step_neither_trips_nor_blinds_the_watchdog(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params = build_params(
        RunOptions(
            mode="realtime",
            record=False,
            node_params={
                CONTROLLER.name: {
                    "stale_timeout_s": STALE_TIMEOUT,
                    "reference_timeout_s": STALE_TIMEOUT,
                    "fifo_priority": 0,
                }
            },
        ),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    ros_processes.start(CONTROLLER.name, ros_argv(CONTROLLER.executable, [path]))
    publishers = (
        ros_probe.publisher(JointState, topics.REFERENCE.resolve(), CONTROL_QOS),
        ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS),
        ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), CONTROL_QOS),
        ros_probe.publisher(JointState, topics.SPOOL.resolve(), CONTROL_QOS),
    )

    def tracking() -> bool:
        recent = _statuses(status, time.monotonic() - 0.5)
        return bool(recent) and recent[-1].level == diag.OK

    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not tracking():
        _drive(publishers, 0.2, 0.0)
    assert tracking(), "controller never reported OK with an in-time driver"
    before = _statuses(status)[-1]
    assert (before.number("faults_total") or 0) == 0

    for offset in (+STEP_S, -STEP_S, +STEP_S):
        start = time.monotonic()
        sent = _drive(publishers, 1.5, offset)
        received = {round(conv.stamp_to_seconds(m.header.stamp) * 1e6) for m in commands.since(start)}
        # The commands answer the stepped driver's samples: they carry its stamps.
        answered = received & {round(s * 1e6) for s in sent}
        assert len(answered) > 0.5 * len(sent), (offset, len(answered), len(sent))
        last = _statuses(status)[-1]
        assert (last.number("faults_total") or 0) == 0, (offset, last.values)
        assert tracking(), (offset, last.message, last.values)
        # The stamp offset is on /diagnostics (transport delay plus the clock offset).
        assert abs((last.number("stamp_offset_s") or 0.0) - offset) < 0.5, last.values
    rejected = [k for k in _statuses(status)[-1].values if k.startswith("rejected.")]
    assert not rejected, rejected

    # Silent with its stamps 5 s ahead: the samples still age by arrival, so the watchdog trips.
    silent = time.monotonic()

    def fault() -> bool:
        recent = _statuses(status, silent)
        return bool(recent) and recent[-1].level == diag.ERROR and "stale" in recent[-1].message

    assert wait_until(fault, 10.0), [s.message for s in _statuses(status, silent)]
    # The fault came within the timeout plus a few diagnostics periods (0.1 s each) and transport.
    first = next(
        t
        for m, t in zip(*status.snapshot(), strict=True)
        if t >= silent
        and any(s.name == diag.CONTROLLER_STATUS and s.level == diag.ERROR for s in diag.parse_diagnostics(m))
    )
    assert first - silent < STALE_TIMEOUT + 2.0, first - silent
    assert (_statuses(status)[-1].number("faults_total") or 0) == 1
    tail = [float(m.effort[0]) for m in commands.since(first)]
    assert tail
    assert all(u == 0.0 for u in tail), tail[:10]


def test_realtime_bag_stamps_are_ros_time(tmp_path: Path, ros_domain: int) -> None:
    result = run_stack(
        RunOptions(
            mode="realtime",
            duration=3.0,
            record=True,
            run_dir=tmp_path,
            bag_dir=tmp_path / "bag",
            progress=False,
            domain_id=ros_domain,
            node_params={CONTROLLER.name: {"fifo_priority": 0}},
        )
    )
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    assert result.bag_dir is not None
    run = load_run(result.bag_dir, progress=False)
    wanted = {topics.JOINT_STATES.name, topics.SERVOVALVE_COMMAND.name, topics.REFERENCE.name}
    assert wanted <= set(run.series)
    for name, series in run.series.items():
        assert len(series) > 100, name
        # The bag counts stamps from its origin (whole seconds of ROS time), the receive times from 0.
        gap = series.stamp + run.stamp_origin_ns * 1e-9 - series.log_ns * 1e-9
        print(f"{name}: {len(series)} messages, stamp - receive time {gap.min():+.4f} .. {gap.max():+.4f} s")
        assert np.all(np.abs(gap) < 1.0), (name, gap.min(), gap.max())
    assert run.diagnostics
    gaps = [r.stamp + run.stamp_origin_ns * 1e-9 - r.log_ns * 1e-9 for r in run.diagnostics]
    print(f"/diagnostics: stamp - receive time {min(gaps):+.4f} .. {max(gaps):+.4f} s")
    assert all(abs(g) < 1.0 for g in gaps), (min(gaps), max(gaps))


# Both layouts: in the container the followers' TimeSources take /clock when the cycle thread polls the
# executor (every few periods), and each node's last report at its end is stamped with its clock then.
@pytest.mark.parametrize("layout", ["processes", "composed"])
def test_lockstep_followers_run_on_sim_time(tmp_path: Path, ros_domain: int, layout: str) -> None:
    # eh-bringup sets use_sim_time on every follower in lockstep (never on the simulator, which owns time).
    params = build_params(RunOptions(mode="lockstep"), tmp_path, tmp_path / "bag")
    assert [n for n, p in params.items() if p.get("use_sim_time")] == [
        "reference_node",
        "controller_node",
        "recorder_node",
    ]
    assert not params["plant_sim_node"].get("use_sim_time", False)
    duration = 2.0
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=duration,
            record=True,
            run_dir=tmp_path / "run",
            bag_dir=tmp_path / "bag",
            progress=False,
            domain_id=ros_domain,
            layout=layout,
        )
    )
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    assert result.bag_dir is not None
    run = load_run(result.bag_dir, progress=False)
    # The controller and the reference stamp their reports with their clock: the simulator's /clock
    # through rclpy's TimeSource, so sim time (0 .. duration), not the system time they arrived at.
    for name in (diag.CONTROLLER_STATUS, diag.REFERENCE_STATUS):
        stamps = [r.stamp for r in run.diagnostics if r.report.name == name]
        assert len(stamps) >= 3, name
        print(f"{name}: {len(stamps)} reports stamped {min(stamps):.3f} .. {max(stamps):.3f} s (sim time)")
        assert all(0.0 <= s <= duration + 0.01 for s in stamps), (name, stamps)
        # (0 until the follower's TimeSource has its first /clock: the start does not wait for it.)
        assert max(stamps) > 0.0, (name, stamps)


def test_the_simulator_publishes_clock_before_the_samples(ros_domain: int) -> None:
    import rclpy
    import rclpy.utilities

    from eh_plant_sim.node import PlantSimNode

    rclpy.init(args=["--ros-args", "-p", "mode:=lockstep"], domain_id=ros_domain)
    node = PlantSimNode()
    node.trigger_configure()  # its publishers are opened in configure
    try:
        order: list[str] = []
        for name in ("_pub_clock", "_pub_piston", "_pub_pressure", "_pub_spool"):
            setattr(node, name, _Recording(name, order))
        node._publish_sample()
        assert order == ["_pub_clock", "_pub_piston", "_pub_pressure", "_pub_spool"]
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()


class _Recording:
    """Stands in for a publisher: notes the order of the publish calls."""

    def __init__(self, name: str, order: list[str]) -> None:
        self.name = name
        self.order = order

    def publish(self, msg: Any) -> None:
        self.order.append(self.name)
