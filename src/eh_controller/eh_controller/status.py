"""The controller's /diagnostics report and view/state, built from its step core (no rclpy)."""

from __future__ import annotations

from eh_controller.core.cycle import Cycle
from eh_controller.core.envelope import EnvelopeState
from eh_controller.core.watchdog import State
from eh_msgs_py import diagnostics as diag

KEY_STAMP_OFFSET = "stamp_offset_s"
"""/diagnostics (real time): newest joint_states stamp minus the local ROS time at its arrival [s]."""


def report(
    core: Cycle,
    *,
    mode: str,
    timing: str,
    law: str,
    limits_source: str,
    recent_rejections: int,
    rejected: dict[str, int],
    node: str = "",
    limit_entries_reported: int = -1,
) -> tuple[int, str, dict[str, object]]:
    """(level, message, values) of one /diagnostics report: the e-stop, the watchdog's state, the
    envelope, the rejections of the window (``recent_rejections``), and the loop statistics of the
    window (read, and so restarted, here). ``limit_entries_reported``: the envelope's entry count at the
    previous report (-1: not tracked); a LIMIT entered and left since then is reported as a LIMIT."""
    watchdog = core.watchdog
    estop = core.estop
    level: int
    if estop.latched:
        level = diag.ERROR
        message = (
            "e-stop: engaged"
            if estop.state == "engaged"
            else "e-stop: latched (released on the panel), waiting for ~/reset_estop"
        )
    elif watchdog.state is State.FAULT:
        level, message = diag.ERROR, f"safe command: {watchdog.reason}"
    elif watchdog.state is State.INIT:
        level, message = diag.WARN, f"safe command: {watchdog.reason}"
    elif core.envelope.state is EnvelopeState.LIMIT:
        level, message = diag.WARN, f"LIMIT: {core.envelope.reason}"
    elif 0 <= limit_entries_reported < core.envelope.limit_entries:
        # Entered and left since the last report (a LIMIT shorter than the report period, or, in
        # lockstep, than the sim time between two reports): the report still says so.
        level, message = diag.WARN, f"LIMIT: {core.envelope.last_reason} (left within this report's window)"
    elif recent_rejections:
        level, message = diag.WARN, f"{recent_rejections} rejected messages"
    else:
        level, message = diag.OK, "tracking"
    realtime = mode == "realtime"
    values: dict[str, object] = {
        diag.KEY_MODE: mode,
        **({diag.KEY_NODE: node} if node else {}),
        "controller": law,
        "u_max": core.u_max,
        diag.KEY_FAULT: watchdog.reason,
        "faults_total": watchdog.faults_total,
        diag.KEY_SAFE_TICKS_TOTAL: watchdog.safe_ticks,
        diag.KEY_ESTOP: str(estop.state),
        diag.KEY_ESTOP_ENGAGED_TOTAL: estop.engagements,
        diag.KEY_ESTOP_RESETS_TOTAL: estop.resets,
        diag.KEY_PLAUSIBILITY_JUMPS_TOTAL: core.plausibility.jumps,
        diag.KEY_PLAUSIBILITY_FROZEN_TOTAL: core.plausibility.frozen_total,
        **(
            {
                diag.KEY_STALE_RECHECKS_TOTAL: watchdog.stale_rechecks,
                diag.KEY_STALE_CLEARED_TOTAL: watchdog.stale_cleared,
                "own_stall_total_s": watchdog.own_stall_total_s,
            }
            if realtime
            else {}
        ),
        **({diag.KEY_TIMER_STEPS_TOTAL: core.timer_steps} if timing == "sensor" else {}),
        **(
            {
                KEY_STAMP_OFFSET: core.latch.stamp_offset,
                diag.KEY_FAULT_SINCE: watchdog.fault_since if watchdog.faults_total else -1.0,
                diag.KEY_LAST_SAMPLE: core.latch.newest_arrival() or -1.0,
            }
            if realtime
            else {}
        ),
        **core.stats.window(),
        **rejected,
        **core.envelope.diagnostics(limits_source),
    }
    return level, message, values


def view_states(core: Cycle, lifecycle: str) -> dict[str, object]:
    """The loop's states for view/state (eh_msgs_py.views.STATE_KEYS): lifecycle, watchdog, fault, the
    e-stop latch (clear, engaged, latched) and the envelope (tracking, limit, off). A state added to
    the node is one more key here, and one more series in the layout's State Transitions panel."""
    watchdog = core.watchdog
    return {
        "lifecycle": lifecycle,
        "watchdog": str(watchdog.state),
        # The watchdog keeps its last reason after recovering: shown while it holds the safe command.
        "fault": watchdog.reason if watchdog.state is not State.RUNNING else "",
        "estop": str(core.estop.state),
        "envelope": core.envelope.shown_state,
    }
