"""``run_stack``: start the loop's processes, watch them for the run's duration, stop every one.

The steps, in order: the checks (:mod:`~eh_bringup.checks`); the run folder and its params file; the
ROS domain; the processes started; in real time the wait for the first tick with good data; the watch
until the run ends; the stop (the loop's nodes first, the recorder last), also on an error or a signal.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from eh_bringup.bringup.checks import check_params
from eh_bringup.bringup.cpu import cpu_since, cpu_times
from eh_bringup.bringup.layout import (
    CONTAINER,
    CONTROLLER,
    RECORDER,
    REFERENCE,
    SIMULATOR,
    URDF_PUBLISHER,
    process_set,
)
from eh_bringup.bringup.logs import exit_reason, log_tail
from eh_bringup.bringup.monitor import Monitor, progress_line, tracking
from eh_bringup.bringup.options import PROG, RunOptions, RunResult
from eh_bringup.bringup.params import build_params
from eh_bringup.bringup.rundir import CONTROLLER_LOG, clear_outputs, timestamp
from eh_bringup.bringup.signals import hold_stop_signals, restore_handlers
from eh_bringup.processes import STOP_TIMEOUT_S, ProcessGroup, ros_argv, write_params_file
from eh_msgs_py.runtime.environment import DomainLease, lease_domain, local_ros_env

STARTUP_TIMEOUT_S = 60.0
"""Longest wait for the nodes to start (imports, JIT compilation, discovery) [s]."""


def run_stack(options: RunOptions) -> RunResult:
    """Start the loop, run it for the duration, stop every process; never leaves one running."""
    check_params(options)
    run_dir, bag_dir, params_path = _prepare_run_dir(options)
    domain, lease = _run_domain(options)
    env = local_ros_env(domain, force=options.domain_id is not None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    monitor: Monitor | None = None
    begin = time.monotonic()
    completed, failure = False, ""
    cpu: dict[str, float] = {}
    group = ProcessGroup(env, run_dir)
    try:
        monitor = Monitor(domain, options.namespace)
        timekeeper = _start(options, group, params_path)
        if options.mode == "realtime":
            _wait_for_tracking(monitor, group)  # wall time counts from the first tick with good data
        begin = time.monotonic()
        cpu_start = cpu_times(group)
        completed, failure = _watch(options, group, monitor, timekeeper, begin)
        monitor.spin_for(0.2)
        cpu = cpu_since(group, cpu_start, monitor.statuses, timekeeper)
    finally:
        # A second Ctrl-C or SIGTERM must not cut the stop short: they are held until it is done.
        held = hold_stop_signals()
        wall = time.monotonic() - begin
        codes = _stop(group)
        statuses = dict(monitor.statuses) if monitor is not None else {}
        history = list(monitor.controller_history) if monitor is not None else []
        if monitor is not None:
            monitor.close()
        if lease is not None:
            lease.close()
        restore_handlers(held)
    return RunResult(
        run_dir,
        bag_dir,
        run_dir / CONTROLLER_LOG,
        codes,
        wall,
        statuses,
        completed,
        domain,
        history,
        cpu,
        failure,
    )


def _prepare_run_dir(options: RunOptions) -> tuple[Path, Path | None, Path]:
    """The run folder (created; an earlier run's outputs removed), the bag folder (None: not recorded),
    and the run's params file, written into the run folder."""
    stamp = timestamp()
    run_dir = options.run_dir or Path("out") / "runs" / stamp
    run_dir.mkdir(parents=True, exist_ok=True)
    clear_outputs(run_dir)
    bag_dir = (options.bag_dir or Path("bags") / stamp) if options.record else None
    params_path = write_params_file(run_dir / "params.yaml", build_params(options, run_dir, bag_dir))
    return run_dir, bag_dir, params_path


def _run_domain(options: RunOptions) -> tuple[int, DomainLease | None]:
    """The run's ROS domain: ``options.domain_id``, else ``ROS_DOMAIN_ID`` of the environment, else one
    leased for the run; and the lease, to close when the run ends (None: nothing leased)."""
    if options.domain_id is not None:
        return options.domain_id, None
    if os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"]), None
    lease = lease_domain()
    return lease.domain_id, lease


def _start(options: RunOptions, group: ProcessGroup, params_path: Path) -> str | None:
    """Start the run's processes in order; the name of the one that owns time (its exit ends a lockstep
    run; None: no simulator)."""
    processes = process_set(
        simulator=options.simulator,
        record=options.record,
        layout=options.layout,
        mode=options.mode,
        recorder_process=options.recorder_process,
        ros2_control=None if options.ros2_control is None else options.ros2_control.resolve(),
    )
    if options.urdf is not None:
        # First, as robot_state_publisher would be: the controller takes the URDF from its topic.
        urdf = ["-p", f"urdf_file:={options.urdf.resolve()}"]
        group.start(URDF_PUBLISHER, ros_argv(URDF_PUBLISHER, extra=urdf, namespace=options.namespace))
    for proc in processes:
        argv = ros_argv(proc.executable, [params_path], args=proc.args, namespace=options.namespace)
        group.start(proc.name, argv)
    return next((p.name for p in processes if SIMULATOR in p.nodes), None)


def _wait_for_tracking(monitor: Monitor, group: ProcessGroup) -> None:
    """Wait until the controller reports OK (start-up and imports done, good data), a process exits, or
    :data:`STARTUP_TIMEOUT_S` passed."""
    start_limit = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < start_limit and not tracking(monitor.statuses):
        monitor.spin_for(0.1)
        if any(not p.running() for p in group.processes.values()):
            break


def _watch(
    options: RunOptions, group: ProcessGroup, monitor: Monitor, timekeeper: str | None, begin: float
) -> tuple[bool, str]:
    """Watch the run from ``begin`` (monotonic [s]) until it ends, printing progress each second:
    whether it completed, and a failure's one-line reason ("" when none).

    It completes when the duration has passed (real time) or when the timekeeper exits cleanly
    (lockstep, within a wall time limit); any other exit ends it as a failure (:func:`_exited`).
    """
    limit = options.wall_timeout or (
        STARTUP_TIMEOUT_S + 30.0 * options.duration if options.mode == "lockstep" else options.duration
    )
    watched = list(group.processes)
    last_print = 0.0
    while (elapsed := time.monotonic() - begin) < limit:
        monitor.spin_for(0.1)
        exited = [name for name in watched if not group[name].running()]
        if exited:
            return _exited(options, group, exited, timekeeper)
        if options.progress and elapsed - last_print >= 1.0:
            last_print = elapsed
            print(progress_line(options.mode, monitor.statuses, elapsed, options.duration), flush=True)
    if options.mode == "realtime":
        return True, ""
    print(f"[{PROG}] lockstep run did not finish within {limit:g} s wall", file=sys.stderr)
    return False, ""


def _exited(
    options: RunOptions, group: ProcessGroup, exited: list[str], timekeeper: str | None
) -> tuple[bool, str]:
    """A lockstep run ends with its timekeeper's clean exit; any other exit is a failure: the last lines
    of each exited process's log on stderr, and the first one's reason."""
    clean = group[exited[0]].popen.returncode == 0
    if options.mode == "lockstep" and exited == [timekeeper] and clean:
        return True, ""
    print(f"[{PROG}] {', '.join(exited)} exited early; see {group.log_dir}", file=sys.stderr)
    for name in exited:
        for line in log_tail(group[name].log_text()):
            print(f"[{PROG}]   {name}: {line}", file=sys.stderr)
    reason = exit_reason(group[exited[0]].log_text(), exited[0])
    return False, reason if reason.startswith(f"{exited[0]}: ") else f"{exited[0]}: {reason}"


def _stop(group: ProcessGroup) -> dict[str, int]:
    """Stop every process; their exit codes. The loop's nodes first (SIGINT to each, then each waited
    for within one :data:`~eh_bringup.processes.STOP_TIMEOUT_S`); the recorder only once they exited,
    so that it has their last messages."""
    end = time.monotonic() + STOP_TIMEOUT_S
    loop = [n for n in (SIMULATOR.name, REFERENCE.name, CONTROLLER.name, CONTAINER) if n in group.processes]
    for name in loop:
        group[name].interrupt()
    for name in loop:
        group[name].stop(max(0.0, end - time.monotonic()))
    return group.stop_all(order=[*loop, RECORDER.name])
