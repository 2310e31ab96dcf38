"""Real-time mode through three processes: the loop tracks and reports its loop statistics; faults.

Timing on this shared machine is noisy, so the bounds are loose and the
timing figures themselves are the benchmark's business. The tracking run
is made with the preset's sensor-triggered timing and the sliding-mode law,
and with the deadline loop and the PID baseline: on a loaded 2-core box
without SCHED_FIFO the deadline loop sees several milliseconds of delay
and stale data, which the PID tolerates and the sliding-mode design (tuned
for the 1 ms zero-delay loop) does not. The fault tests (preset timing)
use a 50 ms watchdog so that scheduling hiccups of other work do not read
as faults. A killed simulator (five kills and restarts) and a killed
controller are tests/test_ros_faults.py's.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import RosProbe, wait_until  # type: ignore[import-not-found]
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import FluidPressure, JointState

from eh_bringup.bringup import (
    CONTROLLER,
    REFERENCE,
    SIMULATOR,
    RunOptions,
    build_params,
    log_metrics,
    run_stack,
)
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STALE_TIMEOUT = 0.05
# No SCHED_FIFO in tests: the machine is shared with other work.
CONTROLLER_PARAMS = {"stale_timeout_s": STALE_TIMEOUT, "reset_after_s": 0.1, "fifo_priority": 0}


# A piston that does not track leaves the Chen reference's own RMS, 17 mm (+-43 mm): each bound fails it.
# composed: the container's ordered cycle, lockstep's timing (0.1-0.2 mm RMS measured, bench.loop);
# driver: the simulator as a stand-in driver in its own process, every command a period late, the
# 'driver' law (0.3 mm measured on a loaded host); processes: every node its own process, the PID
# baseline with the deadline loop (it tolerates the delay jitter of three processes).
LAYOUTS = [
    ("composed", None, None, 0.002),
    ("driver", None, None, 0.005),
    ("processes", "pid", "loop", 0.015),
]


@pytest.mark.parametrize(("layout", "controller", "timing", "bound"), LAYOUTS, ids=[c[0] for c in LAYOUTS])
def test_realtime_run_tracks_and_reports_loop_statistics(
    tmp_path: Path, ros_domain: int, layout: str, controller: str | None, timing: str | None, bound: float
) -> None:
    result = run_stack(
        RunOptions(
            mode="realtime",
            duration=5.0,
            record=False,
            run_dir=tmp_path,
            progress=False,
            domain_id=ros_domain,
            controller=controller,
            layout=layout,
            node_params={CONTROLLER.name: {"timing": timing}} if timing else {},
        )
    )
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    windows = [s for s in result.controller_history if s.number(diag.KEY_PERIOD_MEAN) is not None]
    assert len(windows) >= 10, "too few /diagnostics reports with loop statistics"
    for key in (diag.KEY_JITTER_P99, diag.KEY_COMPUTE_MEAN, diag.KEY_LATENCY_P50, diag.KEY_MISSED):
        assert any(w.number(key) is not None for w in windows), key
    periods = [s.number(diag.KEY_PERIOD_MEAN) for s in windows]
    # Plausible, not a timing goal (late ticks on a loaded machine stretch the mean period).
    assert 0.9e-3 < float(np.median([p for p in periods if p is not None])) < 5e-3
    last = result.statuses[diag.CONTROLLER_STATUS]
    assert (last.number(diag.KEY_TICKS_TOTAL) or 0) > 2500
    # A loop that falls behind its inputs sits on the safe command (stale data); this one must not.
    ok = np.genfromtxt(result.controller_log, delimiter=",", names=True)["ok"]
    engaged = ok[int(np.argmax(ok > 0)) :]
    assert engaged.size > 1000
    assert np.mean(engaged <= 0) < 0.5, f"{np.mean(engaged <= 0):.1%} of the ticks on the safe command"
    log = "controller_node.log" if layout == "processes" else "container.log"
    expected_law = f"law={controller or 'bcsm-hinf'}/" + ("" if controller else "driver")
    assert expected_law in (tmp_path / log).read_text(encoding="utf-8")
    # The simulator counts, per period, how stale the command it applied was.
    plant = result.statuses[diag.PLANT_STATUS]
    delays = [plant.number(key) for key in diag.COMMAND_DELAY_KEYS]
    assert all(d is not None for d in delays), delays
    assert sum(d or 0.0 for d in delays) > 2500
    if layout == "driver":
        # A read-update-write driver applies no command in the period it was sent for.
        assert (delays[0] or 0.0) < 0.05 * sum(d or 0.0 for d in delays), delays
    if layout == "composed":
        # The cycle counts the sub-step each command started acting from (0..10 of the period).
        found = re.search(
            r"commands acting from sub-step \(of 10 per period\): (.*)", (tmp_path / log).read_text()
        )
        assert found, "no sub-step histogram in container.log"
        landed = {int(k): int(v) for k, v in (item.split(": ") for item in found.group(1).split(", "))}
        assert sum(landed.values()) > 2500, landed
        assert all(0 <= k <= 10 for k in landed), landed
    metrics = log_metrics(result.controller_log, last.number("u_max") or math.inf)
    print(f"real-time tracking ({layout}): {metrics}, command delays 0/1/2/3+: {delays}")
    assert metrics["rms_error_m"] < bound


def _start_loop(group: ProcessGroup, tmp_path: Path) -> Path:
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: CONTROLLER_PARAMS}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE, SIMULATOR):
        group.start(node.name, ros_argv(node.executable, [path]))
    return path


def _controller_statuses(received: Any, since: float = 0.0) -> list[diag.StatusReport]:
    return [
        s
        for msg in received.since(since)
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS
    ]


def _commands(received: Any, since: float) -> list[float]:
    return [float(msg.effort[0]) for msg in received.since(since)]


def _wait_tracking(status: Any, timeout: float) -> bool:
    def ok() -> bool:
        recent = _controller_statuses(status, time.monotonic() - 0.5)
        return bool(recent) and bool(recent[-1].level == diag.OK)

    return bool(wait_until(ok, timeout))


def test_bad_messages_and_invalid_parameters_are_rejected(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    _start_loop(ros_processes, tmp_path)
    assert _wait_tracking(status, 60.0), "controller never reported OK"

    # Invalid parameters: each rejected with a reason, the running law untouched.
    before = ros_probe.get_parameters("controller_node", ["controller_kind", "stale_timeout_s"])
    bad: list[dict[str, Any]] = [
        {"stale_timeout_s": -1.0},
        {"controller_kind": "no-such-law"},
        {"controller_overrides": "{u_max: -1.0}"},
        {"limits.max_piston_position": 0.0},
        {"stale_timeout_s": 5.0},
    ]
    for change in bad:
        (result,) = ros_probe.set_parameters("controller_node", change)
        assert not result.successful, change
        assert result.reason, change
        print(f"rejected {change}: {result.reason}")
    assert ros_probe.get_parameters("controller_node", ["controller_kind", "stale_timeout_s"]) == before
    (accepted,) = ros_probe.set_parameters("controller_node", {"recovery_ticks": 30})
    assert accepted.successful
    after = time.monotonic()
    assert wait_until(lambda: len(_commands(commands, after)) > 100, 10.0), "commands stopped"
    assert _controller_statuses(status)[-1].values["controller"].startswith("bcsm-hinf")

    # Malformed and non-finite sensor messages: rejected per reason, the command stays finite and bounded.
    piston = ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS)
    pressure = ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), CONTROL_QOS)
    start = time.monotonic()
    for k in range(40):
        stamp = ros_probe.node.get_clock().now().to_msg()  # ROS time, as a driver stamps
        cases = [
            JointState(name=["piston"], position=[math.nan], velocity=[0.0]),
            JointState(name=["rod"], position=[0.0], velocity=[0.0]),
            JointState(name=["piston"], position=[0.0, 1.0], velocity=[0.0]),
            JointState(name=["piston"], position=[5.0], velocity=[0.0]),
        ]
        msg = cases[k % len(cases)]
        msg.header.stamp = stamp
        piston.publish(msg)
        bad_pressure = FluidPressure(fluid_pressure=math.inf)
        bad_pressure.header.stamp = stamp
        pressure.publish(bad_pressure)
        time.sleep(0.02)
    assert wait_until(
        lambda: all(
            (_controller_statuses(status)[-1].number(f"rejected.{key}") or 0) > 0
            for key in (
                "joint_states.non_finite",
                "joint_states.unknown_name",
                "joint_states.wrong_length",
                "joint_states.out_of_range",
                "load_pressure.non_finite",
            )
        ),
        5.0,
    ), _controller_statuses(status)[-1].values
    u_max = _controller_statuses(status)[-1].number("u_max") or math.inf
    during = _commands(commands, start)
    assert during, "no commands while bad messages arrived"
    assert all(math.isfinite(u) and abs(u) <= u_max for u in during)
    assert _wait_tracking(status, 30.0), "controller did not return to OK after the bad messages"


def _drive(
    ros_probe: RosProbe, publishers: tuple[Any, Any, Any], seconds: float, spool_offset_ns: int
) -> None:
    """Act as a hardware driver at about 200 Hz: the three sensor topics, the spool stamped with an offset."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        now_ns = time.time_ns()  # ROS time (the system clock), as a driver stamps
        msgs = [
            JointState(name=["piston"], position=[0.0], velocity=[0.0]),
            FluidPressure(fluid_pressure=0.0),
            JointState(name=["spool"], position=[0.0], velocity=[0.0]),
        ]
        for msg, offset in zip(msgs, (0, 0, spool_offset_ns), strict=True):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now_ns + offset, 1_000_000_000)
        for publisher, msg in zip(publishers, msgs, strict=True):
            publisher.publish(msg)
        time.sleep(0.005)


def test_sensor_timing_falls_back_to_the_timer_and_says_why(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    # The test is the hardware driver (no simulator): first with one stamp on all three topics,
    # then with the spool stamped 1 us later, so that no sample is ever complete.
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: CONTROLLER_PARAMS}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE):
        ros_processes.start(node.name, ros_argv(node.executable, [path]))
    publishers = (
        ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS),
        ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), CONTROL_QOS),
        ros_probe.publisher(JointState, topics.SPOOL.resolve(), CONTROL_QOS),
    )
    warning = "no new sample with one stamp"
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not _wait_tracking(status, 0.01):
        _drive(ros_probe, publishers, 0.2, 0)
    assert _wait_tracking(status, 0.5), "controller never reported OK with a matched-stamp driver"
    _drive(ros_probe, publishers, 1.0, 0)
    assert warning not in ros_processes[CONTROLLER.name].log_text()
    matched_commands = {msg.header.stamp.nanosec for msg in commands.since(time.monotonic() - 0.5)}

    before = _controller_statuses(status)[-1].number(diag.KEY_TIMER_STEPS_TOTAL) or 0.0
    start = time.monotonic()
    _drive(ros_probe, publishers, 1.5, 1000)
    assert wait_until(lambda: warning in ros_processes[CONTROLLER.name].log_text(), 5.0)
    after = _controller_statuses(status)[-1].number(diag.KEY_TIMER_STEPS_TOTAL) or 0.0
    # The timer kept stepping at about 1 kHz (at least a few hundred steps in 1.5 s) ...
    assert after - before > 300, (before, after)
    # ... so commands kept coming, and the law kept running on the fresh data.
    assert len(_commands(commands, start)) > 300
    assert _wait_tracking(status, 1.0)
    assert len(matched_commands) > 20, "no commands while the driver's stamps matched"
