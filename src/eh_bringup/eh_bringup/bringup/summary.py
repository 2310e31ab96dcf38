"""The end of a run: how it went, its CPU, its bag's report or its log's metrics; the exit status."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

from eh_bringup.bringup.metrics import format_metrics, log_metrics, reported_u_max
from eh_bringup.bringup.options import PROG, RunResult
from eh_bringup.bringup.rundir import METRICS_FILE, REPORT_DIR
from eh_bringup.processes import executable
from eh_msgs_py import diagnostics as diag

KEY_FAULTS_TOTAL = "faults_total"
"""The controller's watchdog faults (running -> safe command) since start, on its /diagnostics."""


def _counters_note(values: dict[str, str], mode: str) -> str:
    """What the controller's counters count, and which of them says whether the run was good."""
    try:
        share = f", {int(values[diag.KEY_MISSED_TOTAL]) / int(values[diag.KEY_TICKS_TOTAL]) * 100:.2g} % here"
    except (KeyError, ValueError, ZeroDivisionError):
        share = ""
    missed = (
        "0 in lockstep, which has no deadlines"
        if mode == "lockstep"
        else "ticks that started over 1.5 periods after the one before or computed for over a period"
        f"{share}: this host's scheduling, which the watchdog tolerates, not a fault"
    )
    return (
        f"({diag.KEY_MISSED_TOTAL}: {missed}; {diag.KEY_SAFE_TICKS_TOTAL}: ticks on the safe command, "
        f"the wait for the first data included; {diag.KEY_REJECTED_TOTAL}: input messages the contract's "
        f"checks refused. Whether the run was good: {KEY_FAULTS_TOTAL} (0: the watchdog never stopped "
        "the law) and the tracking error below)"
    )


def summarise(result: RunResult, duration: float, mode: str) -> int:
    """Print how the run went and its metrics; exit status 0 when it completed with metrics."""
    controller = result.statuses.get(diag.CONTROLLER_STATUS)
    plant = result.statuses.get(diag.PLANT_STATUS)
    print(f"[{PROG}] run folder {result.run_dir} (node logs, params.yaml, controller.csv)")
    print(f"[{PROG}] exit codes: " + ", ".join(f"{n}={c}" for n, c in result.exit_codes.items()))
    if mode == "lockstep":
        sim = plant.number("sim_time_s") if plant else None
        sim = duration if result.completed else (sim or 0.0)
        print(
            f"[{PROG}] lockstep: {sim:g} s simulated in {result.wall_time:.1f} s wall "
            f"({sim / result.wall_time:.2f} sim s per wall s, start-up included)"
        )
    if controller is not None:
        values = controller.values
        keys = (
            diag.KEY_TICKS_TOTAL,
            diag.KEY_MISSED_TOTAL,
            diag.KEY_SAFE_TICKS_TOTAL,
            diag.KEY_REJECTED_TOTAL,
            KEY_FAULTS_TOTAL,
        )
        print(f"[{PROG}] controller: " + ", ".join(f"{k}={values.get(k, '?')}" for k in keys))
        print(f"[{PROG}]   {_counters_note(values, mode)}")
    if result.cpu_seconds and result.wall_time > 0:
        usage = ", ".join(
            f"{n} {c / result.wall_time * 100:.0f} %"
            for n, c in result.cpu_seconds.items()
            if math.isfinite(c)
        )
        if usage:
            print(f"[{PROG}] CPU over the run (100 % = one core): {usage}")
    code = 0 if result.completed else 1
    reported = False
    bag = result.bag_dir if result.bag_dir is not None and result.bag_dir.exists() else None
    if bag is not None and result.failure and _holds_no_messages(bag):
        # A run that failed at start: its bag is a footer and nothing else, which every eh-bag command
        # refuses; kept, each failed try would leave one more under bags/. The node logs stay.
        shutil.rmtree(bag)
        print(f"[{PROG}] bag {bag} removed: it holds no messages (the run failed at start)")
        bag = None
    if bag is not None:
        print(f"[{PROG}] bag {bag}")
        figures = result.run_dir / REPORT_DIR
        reported = _bag_report(bag, figures)
        if reported:
            print(f"[{PROG}] report and figures in {figures}")
    if not reported and not (result.failure and not result.controller_log.exists()):
        try:
            metrics = log_metrics(result.controller_log, reported_u_max(result.statuses))
        except (OSError, ValueError) as err:
            print(f"[{PROG}] no metrics: {err}", file=sys.stderr)
            code = 1
        else:
            print(f"[{PROG}] tracking (controller log {result.controller_log}): {format_metrics(metrics)}")
            text = json.dumps(metrics, indent=2) + "\n"
            (result.run_dir / METRICS_FILE).write_text(text, encoding="utf-8")
    if result.failure:
        # The reason last, where the user looks (after everything on stdout).
        sys.stdout.flush()
        print(f"{PROG}: error: {result.failure}", file=sys.stderr)
        return 1
    return code


def _bag_report(bag: Path, out: Path) -> bool:
    """Run ``eh-bag report BAG --out DIR``; True when it succeeded (its output is shown)."""
    try:
        command = [executable("eh-bag"), "report", str(bag), "--out", str(out)]
    except FileNotFoundError:
        return False
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        print(f"[{PROG}] eh-bag report failed: {(done.stderr or done.stdout).strip()[:300]}", file=sys.stderr)
        return False
    print(done.stdout.rstrip())
    return True


def _holds_no_messages(bag: Path) -> bool:
    """True when the bag's metadata says it holds no messages (a recorder that stopped before any)."""
    from eh_bag.storage import BagError, read_metadata  # noqa: PLC0415 - only for a failed run

    try:
        return read_metadata(bag).get("message_count") == 0
    except BagError:
        return False
