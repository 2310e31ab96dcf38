"""The latched e-stop and the plausibility faults with real processes (issue 29).

E-stop: the real-time loop (controller, reference, simulator: three
processes); the operator's panel is another process (tests/helpers/estop_panel.py)
that publishes ``/eh/estop`` and calls ``~/reset_estop``. Engaged, every
command is 0 until the reset; the reset is refused while the panel still
says true; the latch holds when the panel's process dies, when it says
false, across a lifecycle deactivate/activate of the controller; after the
reset the law commands again.

Plausibility: lockstep runs (deterministic) with the simulator's
``sensor_fault.*`` freezing the piston position or making it jump, with the
``rig`` sensors: the fault is found and named, and it is the run's only
fault (no false one before it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, safety, wait_until
from helpers.safety import NODE
from lifecycle_msgs.msg import Transition  # type: ignore[import-untyped]
from lifecycle_msgs.srv import ChangeState  # type: ignore[import-untyped]

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, build_params, run_stack
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# The preset's SCHED_FIFO kept: at normal priority on a busy host the controller's EventsExecutor fell
# behind its 1 kHz callbacks, its services and reports with them (tests/system/test_ros_realtime.py).
CONTROLLER_PARAMS = {"stale_timeout_s": 0.05, "reset_after_s": 0.1}
SETTLE = 0.05
"""A command received this long after the report of a transition was published after it [s] (1 kHz)."""


def _change(probe: RosProbe, transition: int) -> bool:
    request = ChangeState.Request()
    request.transition.id = transition
    return bool(probe.call(ChangeState, f"{NODE}/change_state", request, timeout=30.0).success)


def test_estop_latches_until_a_deliberate_reset(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    # The commands are checked in the controller's own per-tick log (steady time, the same clock as
    # time.monotonic() here): a 1 kHz subscription in this process falls behind on a loaded machine.
    log_path = tmp_path / "controller.csv"
    controller_params = {**CONTROLLER_PARAMS, "log_path": str(log_path)}
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: controller_params}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    for node in (CONTROLLER, REFERENCE, SIMULATOR):
        ros_processes.start(node.name, ros_argv(node.executable, [path]))

    assert wait_until(lambda: safety.is_tracking(status), 90.0), "the law never engaged"
    assert safety.statuses(status)[-1].values[diag.KEY_ESTOP] == "clear"

    # Engaged by another process.
    start = time.monotonic()
    panel = safety.panel(ros_processes, "panel_on", "publish", "true")
    engaged = safety.first_report(status, start, "engaged")
    # The refusal while the panel still says true, from yet another process.
    refused = safety.reset(ros_processes, "reset_refused")
    assert refused.get("success") is False, refused
    assert "still engaged" in refused["message"], refused

    # The panel's process dies: the latch holds.
    panel.kill()
    killed = time.monotonic()
    time.sleep(1.0)
    safety.first_report(status, killed + 0.5, "engaged")
    # The panel says false: still latched, waiting for the reset.
    released_at = time.monotonic()
    safety.panel(ros_processes, "panel_off", "publish", "false")
    safety.first_report(status, released_at, "latched")
    time.sleep(0.5)

    # A lifecycle deactivate / activate does not reset it.
    assert _change(ros_probe, Transition.TRANSITION_DEACTIVATE)
    assert _change(ros_probe, Transition.TRANSITION_ACTIVATE)
    safety.still_latched_after_activation(status)

    # The deliberate reset: accepted, the law commands again.
    reset_at, cleared = safety.reset_until_tracking(ros_processes, status)
    last = safety.statuses(status, cleared)[-1]
    assert last.number(diag.KEY_ESTOP_ENGAGED_TOTAL) == 1
    assert last.number(diag.KEY_ESTOP_RESETS_TOTAL) == 1
    time.sleep(1.0)

    assert ros_processes.processes[CONTROLLER.name].stop() == 0
    log = np.genfromtxt(log_path, delimiter=",", names=True)
    # Every tick from the engaged report (and a settling margin: the latch was set before it went
    # out) to the reset command 0, the deactivated seconds excepted (no ticks logged then).
    safety.assert_latched(log["t"], log["u"], engaged + SETTLE, reset_at, more_than=1000)
    after = log[log["t"] >= cleared]
    assert (after["u"] != 0.0).any()
    assert after["ok"].any()


def _faulty_run(tmp_path: Path, ros_domain: int, **fault: Any) -> tuple[diag.StatusReport, np.ndarray, str]:
    node_params = {
        SIMULATOR.name: {"sensors_preset": "rig", **{f"sensor_fault.{k}": v for k, v in fault.items()}},
    }
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=2.0,
            record=False,
            run_dir=tmp_path,
            progress=False,
            domain_id=ros_domain,
            node_params=node_params,
        )
    )
    assert result.completed, f"lockstep run did not complete; logs in {tmp_path}"
    logs = "".join(p.read_text(errors="replace") for p in tmp_path.glob("*.log"))
    log = np.genfromtxt(result.controller_log, delimiter=",", names=True)
    return result.statuses[diag.CONTROLLER_STATUS], log, logs


def test_a_frozen_position_with_the_valve_open_is_a_sensor_fault(tmp_path: Path, ros_domain: int) -> None:
    final, log, logs = _faulty_run(tmp_path, ros_domain, kind="freeze", start_s=1.0, duration_s=0.3)
    assert final.number(diag.KEY_PLAUSIBILITY_FROZEN_TOTAL) == 1
    # The reading's return to the true position may itself jump (the piston moved while it was frozen):
    # the same fault, not a second one.
    assert final.number(diag.KEY_PLAUSIBILITY_JUMPS_TOTAL) in (0, 1)
    assert final.number("faults_total") == 1
    assert "position frozen at" in logs, logs[-2000:]
    # Found within 50 ms of the freeze (the valve is open: the law chases the reference), the safe
    # command while it lasts, and not before it (no false fault with the rig's quantised sensor).
    t = log["t"] - log["t"][0]
    safe = t[(log["ok"] == 0) & (t > 0.5)]
    assert safe.size
    assert 1.0 < safe[0] <= 1.05, safe[:3]
    assert log["ok"][(t > 0.5) & (t < 1.0)].all()
    assert (log["u"][(t >= safe[0]) & (t < 1.3)] == 0.0).all()


def test_a_position_jump_beyond_the_velocity_limit_is_a_sensor_fault(tmp_path: Path, ros_domain: int) -> None:
    final, log, logs = _faulty_run(
        tmp_path, ros_domain, kind="jump", start_s=1.0, duration_s=0.2, jump_m=0.01
    )
    # Out at 1.0 s and back at 1.2 s: two jumps, each a (brief) fault of its own.
    assert final.number(diag.KEY_PLAUSIBILITY_JUMPS_TOTAL) == 2
    assert final.number(diag.KEY_PLAUSIBILITY_FROZEN_TOTAL) == 0
    assert final.number("faults_total") == 2
    assert "position jumped" in logs, logs[-2000:]
    t = log["t"] - log["t"][0]
    unsafe = np.flatnonzero((log["ok"] == 0) & (t > 0.5))
    assert [round(t[i], 3) for i in unsafe] == [1.0, 1.2], t[unsafe]


def _report_stamp(received: Any, since: float, estop: str) -> float:
    """Header stamp [s] (ROS time: sim time in lockstep) of the first report after ``since`` in ``estop``."""
    safety.first_report(received, since, estop)
    messages, times = received.snapshot()
    for msg, t in zip(messages, times, strict=True):
        reports = [s for s in diag.parse_diagnostics(msg) if s.name == diag.CONTROLLER_STATUS]
        if t >= since and reports and reports[0].values.get(diag.KEY_ESTOP) == estop:
            return float(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    raise AssertionError("report vanished")


def _last_report_stamp(received: Any, since: float, until: float, estop: str) -> float:
    """Header stamp [s] (ROS time) of the last report received in [since, until) in ``estop``."""
    stamps = [
        float(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        for msg, t in zip(*received.snapshot(), strict=True)
        if since <= t < until
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS and s.values.get(diag.KEY_ESTOP) == estop
    ]
    assert stamps, f"no report in {estop}"
    return max(stamps)


def test_estop_in_the_containers_lockstep_cycle(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    """The composed layout's cycle takes the e-stop itself each period: eh-bringup as a user runs it."""
    run_dir = tmp_path / "run"
    script = str(Path(sys.executable).parent / "eh-bringup")
    argv = [script, "run", "--mode", "lockstep", "--duration", "1000", "--no-record", "--quiet"]
    ros_processes.start("eh-bringup", [*argv, "--run-dir", str(run_dir)])
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    assert wait_until(lambda: any(s.message == "tracking" for s in safety.statuses(status)), 120.0)
    start = time.monotonic()
    safety.panel(ros_processes, "panel_on", "publish", "true")
    engaged = _report_stamp(status, start, "engaged")
    time.sleep(2.0)
    refused = safety.reset(ros_processes, "reset_refused")
    assert refused.get("success") is False, refused
    released = time.monotonic()
    ros_processes.processes["panel_on"].kill()
    safety.panel(ros_processes, "panel_off", "publish", "false")
    safety.first_report(status, released, "latched")
    time.sleep(1.0)
    reset_at = time.monotonic()
    assert safety.reset(ros_processes, "reset_ok").get("success") is True
    cleared = _report_stamp(status, reset_at, "clear")
    time.sleep(2.0)
    assert ros_processes.processes["eh-bringup"].stop(timeout=60.0) in (0, 130), "eh-bringup did not stop"
    log = np.genfromtxt(run_dir / "controller.csv", delimiter=",", names=True)
    # From the first report that says engaged to the last one that still said latched before the reset
    # was asked for (ROS time = sim time; the reports come every 0.1 s of the steady clock, several
    # times that in sim time when lockstep runs faster than real time): every tick latched, all 0; after
    # the reset the law commands again.
    last_latched = _last_report_stamp(status, released, reset_at, "latched")
    safety.assert_latched(log["t"], log["u"], engaged, last_latched, more_than=100)
    after = log[log["t"] > cleared + 0.1]
    assert (after["u"] != 0.0).any()
