"""The e-stop and envelope checks the system tests share: the loop of three processes
(tests/system/test_ros_estop.py), the loop on a ros2_control rig (tests/system/test_ros2_control_safety.py)
and eh-bringup with a URDF (tests/system/test_ros_envelope.py). The controller's reports on /diagnostics,
the operator's panel (``estop_panel.py`` beside this module, another process), the latched commands, a
LIMIT entered and left in the report of an eh-bringup run."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eh_bringup.processes import ManagedProcess, ProcessGroup
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from helpers import Received, wait_until

PANEL = Path(__file__).resolve().parent / "estop_panel.py"
NODE = topics.DEFAULT_NAMESPACE + "/controller_node"
BIN = Path(sys.executable).parent


def statuses(received: Received, since: float = 0.0) -> list[diag.StatusReport]:
    """The controller's reports in the /diagnostics messages received at or after ``since``."""
    return [
        s
        for msg in received.since(since)
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS
    ]


def is_tracking(received: Received) -> bool:
    """The controller's latest report says tracking."""
    reports = statuses(received)
    return bool(reports) and reports[-1].message == "tracking"


def first_report(received: Received, since: float, estop: str, timeout: float = 30.0) -> float:
    """Receive time [s] of the first controller report after ``since`` with ``estop`` in that state."""
    found: list[float] = []

    def seen() -> bool:
        messages, times = received.snapshot()
        for msg, t in zip(messages, times, strict=True):
            if t < since:
                continue
            for s in diag.parse_diagnostics(msg):
                if s.name == diag.CONTROLLER_STATUS and s.values.get(diag.KEY_ESTOP) == estop:
                    found.append(t)
                    return True
        return False

    assert wait_until(seen, timeout), f"no controller report with estop={estop} in {timeout} s"
    return found[0]


def panel(group: ProcessGroup, name: str, *args: str) -> ManagedProcess:
    """The operator's panel, a process of ``group``: ``publish true|false`` or ``reset``."""
    return group.start(name, [sys.executable, str(PANEL), *args])


def reset(group: ProcessGroup, name: str) -> dict[str, Any]:
    """The panel's ``~/reset_estop`` call on the controller, from another process: its JSON answer."""
    proc = panel(group, name, "reset", "--node", NODE)
    proc.popen.wait(timeout=60)
    lines = [line for line in proc.log_text().splitlines() if line.startswith("{")]
    assert lines, proc.log_text()
    return dict(json.loads(lines[-1]))


def still_latched_after_activation(received: Received) -> None:
    """Called as the lifecycle activate returns: a report that says latched half a second on (1 s
    waited), so the activation did not reset the latch."""
    reactivated = time.monotonic()
    time.sleep(1.0)
    first_report(received, reactivated + 0.5, "latched")


def reset_until_tracking(group: ProcessGroup, received: Received) -> tuple[float, float]:
    """The deliberate reset from another process: accepted, a report that says clear, the law tracking
    again. (the reset's request, the clear report's receive time) [s, time.monotonic()]."""
    reset_at = time.monotonic()
    accepted = reset(group, "reset_ok")
    assert accepted["success"] is True, accepted
    cleared = first_report(received, reset_at, "clear")
    assert wait_until(lambda: is_tracking(received), 30.0), "not tracking after the reset"
    return reset_at, cleared


def assert_latched(t: np.ndarray, u: np.ndarray, since: float, until: float, more_than: int) -> None:
    """The commands ``u`` at times ``t`` in [since, until] are more than ``more_than`` (not a rig or a
    log that got nothing) and every one 0.0."""
    latched = u[(t >= since) & (t <= until)]
    assert latched.size > more_than, latched.size
    assert (latched == 0.0).all(), latched[latched != 0.0][:5]


def assert_limit_entered_and_left(report: dict[str, Any]) -> dict[str, Any]:
    """A run's report (eh-bag's report.json) with the velocity limit 0.5 m/s from the robot_description
    topic: LIMIT entered (for less than 3 s in all) and left by itself. Its envelope section."""
    envelope: dict[str, Any] = report["envelope"]
    assert envelope, {k: report[k] for k in ("totals", "watchdog_events", "missing_topics", "problems")}
    assert envelope["limits_source"] == "robot_description topic"
    assert envelope["velocity_limit_m_s"] == 0.5
    assert envelope["limit_entries"] >= 1
    assert 0.0 < envelope["limit_time_s"] < 3.0
    events = [e["message"] for e in report["watchdog_events"]]
    entered = [i for i, m in enumerate(events) if m.startswith("LIMIT: speed")]
    assert entered, events
    assert any(m == "tracking" for m in events[entered[0] + 1 :]), f"LIMIT never left: {events}"
    return envelope


def completed_run(
    args: Sequence[str], env: dict[str, str], run_dir: Path
) -> tuple[subprocess.CompletedProcess[str], dict[str, Any]]:
    """``eh-bringup run ARGS`` (the installed script; ARGS with ``--run-dir run_dir``) ended with exit
    status 0 within 240 s: its output and its bag report's JSON (``run_dir/report/report.json``)."""
    done = subprocess.run(
        [str(BIN / "eh-bringup"), "run", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    report: dict[str, Any] = json.loads((run_dir / "report" / "report.json").read_text(encoding="utf-8"))
    return done, report
