"""``container``: several nodes of the loop in one process on one executor, and the ordered cycle.

    container --nodes reference,controller,simulator --ros-args --params-file realtime.yaml
    ros2 run eh_bringup container --nodes reference,controller --ros-args --params-file F

ROS 2's component container, for rclpy (Jazzy's rclpy has none): one
``rclpy.init`` with the process's ``--ros-args`` (each node reads its own
section of the params file by its name), the chosen nodes constructed in one
context, one executor. Every node keeps its name, parameters, topics and its
own console script; a driver or a recorder in another process sees the same
topics. Between nodes of one process a message still goes through DDS, but
inside one participant (no SHM or UDP), and a 1 kHz subscription costs a few
percent of a core instead of 19 % between processes (issue 12's experiment).

With reference and controller in the process (a driver elsewhere), the
controller samples the reference node directly at each piston sample's
stamp (``ReferenceNode.cycle``), instead of a 1 kHz reference topic and
timer between them; the reference is still published, for the recorder.

With reference, controller and simulator in the process each control period
runs in a fixed order on one thread, as ros2_control's read, update, write
(:func:`run_cycle`): the simulator publishes the sample at the period
boundary, the reference publishes ref(t_k), the controller takes both
directly (the same parsers and watchdog as from DDS) and publishes its
command, and the simulator applies it from the sub-step it was ready in
(real time) or from t_k (lockstep). The executor spins in the main thread
(parameters, services, diagnostics timers, messages from other processes);
the cycle runs in a thread of its own.

- lockstep: the cycle runs as fast as it can, after the simulator's and the
  reference's start gates opened (the recorder's subscriptions matched); the
  commands equal the offline loop's (``eh-sim``) and those of the
  separate-process layout.
- real time: the cycle sleeps to each period boundary of the steady clock.
  A period the loop wakes too late for is not skipped: its physics is caught
  up with the held command (the rig does not wait), counted as
  ``late_periods_total`` on the simulator's /diagnostics.

The recorder (``--nodes ...,recorder``) runs its own take loop in a thread
(:mod:`eh_bag.recorder_node`; it is not spun by the executor) and is stopped
last, after the loop's nodes flushed their last samples to it. Hosted here,
it takes the loop's 1 kHz topics at publication once the start gates opened
(:func:`record_at_publication`): no delivery inside the participant and no
take, and a publication only when another process subscribes to the topic.
So a lockstep cycle running at several times real time loses nothing to a
full transport queue (measured: 4513 and 4977 of 5000 commands in two 5 s
runs with the recorder in its own process on a loaded host, all 5000 in the
container). In real time eh-bringup hosts it
here too when the container runs the simulator: the cycle's five publications
per period then go to no other process (a quarter less CPU for the run; the
cycle catches up more late periods, the recorder's thread holding the
interpreter lock, with the same tracking: docs/performance.md, "The recorder
in the container"). With a driver elsewhere it runs beside the container.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
import rclpy.utilities
from rclpy.clock import ROSClock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from eh_bag.storage import BagError
from eh_msgs_py.params import ParameterError
from eh_msgs_py.runtime.environment import dds_profile_env
from eh_msgs_py.runtime.heap import freeze_heap
from eh_msgs_py.runtime.scheduling import HELPER_PRIORITY_BELOW, fifo_priorities
from eh_msgs_py.runtime.signals import PARENT_PID_ENV, SHUTDOWN, install_shutdown_signals
from eh_msgs_py.runtime.spinning import make_executor
from eh_msgs_py.runtime.startup import bring_up, check_parameter_overrides, init_ros, rcl_error_text

PROG = "container"
NODE_KINDS = ("recorder", "reference", "controller", "simulator")
"""What ``--nodes`` may name, in construction order (the recorder subscribes first; the reference and the
controller are ready before the simulator publishes its first sample)."""
ADAPTER = "ros2_control"
"""The ros2_control adapter's key among the hosted nodes (``--ros2-control FILE``)."""
CYCLE_NODES = frozenset(("reference", "controller", "simulator"))
"""With all of these in the process, the ordered cycle drives them."""
CYCLE_PRIORITY = 50
"""SCHED_FIFO priority of the real-time cycle thread (ros2_control's default for its update loop). The
thread sleeps most of each period (about 0.3 ms of work in 1 ms), so it cannot starve the machine, and
Linux's RT throttling keeps 5 % for the rest in any case."""
THREAD_PRIORITY = CYCLE_PRIORITY - HELPER_PRIORITY_BELOW
"""SCHED_FIFO priority of the container's other threads (DDS) in real time: above ordinary processes,
below the cycle (eh_msgs_py.runtime.scheduling.fifo_priorities)."""
SWITCH_INTERVAL_S = 5e-4
"""Interpreter-lock switch interval in real time: a waking cycle thread waits at most this long for the
lock (Python's default 5 ms would be five control periods)."""
POLL_EVERY_PERIODS = 10
"""With the cycle, the executor is polled (``spin_once(0)``, one event) by the cycle thread every this
many periods in real time instead of spun by the main thread: a spinning EventsExecutor held the
interpreter lock for over 1 ms at times (measured: 381-511 late periods in 9-11 s with the executor in
the main thread, the cycle thread under SCHED_FIFO, where a bare SCHED_FIFO sleep loop had none). A
poll costs 70-110 us of CPU even with nothing to do; every 10 periods (100 events a second against the
30 the three diagnostics timers make) it costs the cycle 7-11 us a period instead of 17-27 us."""
POLL_EVERY_PERIODS_LOCKSTEP = 16
"""The same in lockstep, where the followers' /clock subscriptions give the executor work every period:
polled every 4 periods the composed lockstep run spent about a fifth of its time there and ran 2.47-2.87x
real time, every 16 periods 4.58-4.97x (three alternating 10 s runs each, 2026-12-15; every 64: the
same as 16). The diagnostics timers (10 Hz of sim time) still fire every 100 periods."""


@dataclass
class CycleStats:
    """What the cycle thread counted."""

    periods: int = 0
    late_periods: int = 0
    late_bursts: int = 0
    """Wake-ups that found one or more periods missed."""
    longest_burst: int = 0
    """Most periods missed at one wake-up."""
    bursts: list[tuple[int, int]] = field(default_factory=list)
    """(period index, periods missed) of the first late wake-ups, for the log."""
    worst_wake_late_s: float = 0.0
    landed: dict[int, int] = field(default_factory=dict)
    """Real time: periods per sub-step their command started acting at (0: from the boundary; the
    number of sub-steps: not within its period)."""
    wall_s: float = 0.0
    """Steady time from the first period to the last [s] (the cycle's speed: periods x period / wall)."""
    error: BaseException | None = None


def _factory(
    kind: str, cycle: bool, built: dict[str, Node], kinds: Sequence[str], fed: bool = False
) -> Callable[[], Node]:
    """How to build ``kind``: driven by the cycle (``cycle``), or, for a reference and a controller
    without the simulator, the reference sampled by the controller at each sensor sample directly;
    ``fed``: the controller's sensor inputs handed over by the ros2_control adapter."""
    paired = "reference" in built and not cycle
    # The node packages are imported only when asked for, so a container of two loads no third.
    if kind == "recorder":
        from eh_bag.recorder_node import Recorder  # noqa: PLC0415

        return Recorder
    if kind == "reference":
        from eh_reference.node import ReferenceNode  # noqa: PLC0415

        # With the controller here, the cycle or the controller samples it: no subscription or timer.
        return lambda: ReferenceNode(cycle=cycle or "controller" in kinds)
    if kind == "controller":
        from eh_controller.node import ControllerNode  # noqa: PLC0415

        source = getattr(built["reference"], "cycle", None) if paired else None
        return lambda: ControllerNode(cycle=cycle, reference_source=source, fed=fed)
    if kind == "simulator":
        from eh_plant_sim.node import PlantSimNode  # noqa: PLC0415

        return lambda: PlantSimNode(cycle=cycle)
    raise ValueError(f"--nodes: {kind!r} is not one of {', '.join(NODE_KINDS)}")


def parse_nodes(text: str) -> list[str]:
    """``"reference,controller"`` -> the kinds in construction order; ValueError naming a bad one."""
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    for kind in kinds:
        if kind not in NODE_KINDS:
            raise ValueError(f"--nodes: {kind!r} is not one of {', '.join(NODE_KINDS)}")
    if not kinds:
        raise ValueError("--nodes: name at least one of " + ", ".join(NODE_KINDS))
    return [k for k in NODE_KINDS if k in kinds]


def _sleep_until(deadline_ns: int, stop: threading.Event) -> int:
    """Sleep to ``deadline_ns`` on the steady clock (absolute, so no drift); the wake-up time."""
    now = time.monotonic_ns()
    while now < deadline_ns and not stop.is_set():
        time.sleep((deadline_ns - now) * 1e-9)
        now = time.monotonic_ns()
    return now


def take_over_clocks(nodes: dict[str, Node]) -> list[Any]:
    """Lockstep with the cycle: the ROS clocks of the simulator's followers in this process, set by the
    cycle at each sample instead of by their /clock subscriptions, which are destroyed.

    Each node that follows sim time (``use_sim_time``) has rclpy's TimeSource subscription to /clock; in
    the container every /clock the simulator publishes went to each of them (a delivery inside the
    participant, then a callback of the executor, which the cycle polls only every
    :data:`POLL_EVERY_PERIODS_LOCKSTEP` periods, so their clocks lagged up to that many periods). The
    cycle sets their clocks to each sample's stamp itself (``set_ros_time_override``, what the TimeSource's
    callback does); /clock is still published, for other processes and the bag. rclpy has no public
    accessor for a node's TimeSource: where its ``_time_source`` is missing, the node keeps its
    subscription (slower, the same times).
    """
    clocks: list[Any] = []
    for kind, node in nodes.items():
        source = getattr(node, "_time_source", None)
        subscription = getattr(source, "_clock_sub", None)
        clock = node.get_clock()
        if kind == "simulator" or subscription is None:
            continue
        if not (isinstance(clock, ROSClock) and clock.ros_time_is_active):
            continue
        if not node.destroy_subscription(subscription):
            continue  # not the node's (rclpy would not destroy it): it keeps following /clock
        source._clock_sub = None  # type: ignore[union-attr]
        clocks.append(clock)
    return clocks


def record_at_publication(recorder: Any, nodes: dict[str, Node]) -> list[str]:
    """Hand the hosted recorder the messages of this process's publishers at publication
    (:meth:`eh_bag.recorder_node.Recorder.record_from`), for each recorded topic that one node here
    publishes; the names of those topics. The others (/diagnostics, a topic published here by no node
    or by several) stay subscribed over DDS."""
    owners: dict[str, list[tuple[Node, Any]]] = {}
    for kind, node in nodes.items():
        if kind != "recorder":
            for publisher in node.publishers:
                owners.setdefault(publisher.topic_name, []).append((node, publisher))
    return [name for name, found in owners.items() if len(found) == 1 and recorder.record_from(*found[0])]


def run_cycle(
    sim: Any,
    reference: Any,
    controller: Any,
    stop: threading.Event,
    poll: Callable[[], None] = lambda: None,
    clocks: Sequence[Any] = (),
    on_start: Callable[[], None] = lambda: None,
) -> CycleStats:
    """Drive the three nodes, one period after another, until ``stop`` or the simulator is done.

    Per period k: read (the simulator publishes and returns the sample at
    t_k), update (the reference publishes ref(t_k); the controller steps on
    both and publishes u_k), write (the simulator integrates [t_k, t_k+1] with
    u_k from the sub-step it was ready in, the held command before it). In
    real time the thread first sleeps to t_k; periods it woke too late for
    are integrated with the held command (late, counted) before the sample
    is taken at the newest boundary. Every :data:`POLL_EVERY_PERIODS` periods
    (lockstep: :data:`POLL_EVERY_PERIODS_LOCKSTEP`), right after the write,
    ``poll`` does the executor's other work (timers, services) on this same
    thread, in the slack before the next boundary. ``clocks`` (lockstep,
    :func:`take_over_clocks`) are set to each sample's stamp right after the read.
    ``on_start`` runs once the start gates opened, before the first period.
    """
    stats = CycleStats()
    commands: list[Any] = []
    controller.command_sink = commands.append
    realtime = sim.mode == "realtime"
    poll_every = POLL_EVERY_PERIODS if realtime else POLL_EVERY_PERIODS_LOCKSTEP
    period_ns = int(sim.period_ns)
    substeps = int(sim.substeps)
    substep_ns = max(period_ns // substeps, 1)
    try:
        while not (sim.started and reference.started):
            if stop.is_set() or sim.done:
                return stats
            poll()
            time.sleep(0.001)
        on_start()
        if realtime:
            sim.restart_schedule()  # the start-up (bring-up, heap freeze) is not late periods
        begin = time.monotonic()
        while not stop.is_set() and not sim.done:
            boundary = int(sim.now_ns())
            if realtime:
                now = _sleep_until(boundary, stop)
                missed = 0
                while now - boundary >= period_ns and not sim.done:
                    sim.cycle_write(None, 0, late=True)
                    missed += 1
                    boundary += period_ns
                if missed:
                    stats.late_periods += missed
                    stats.late_bursts += 1
                    stats.longest_burst = max(stats.longest_burst, missed)
                    if len(stats.bursts) < 20:
                        stats.bursts.append((stats.periods, missed))
                stats.worst_wake_late_s = max(stats.worst_wake_late_s, (now - boundary) * 1e-9)
            piston, pressure, spool = sim.cycle_read()
            # boundary: the steady-clock deadline; the sample's stamp (ROS time) is stamp_ns().
            stamp_ns = int(sim.stamp_ns())
            if clocks:
                sim_time = Time(nanoseconds=stamp_ns, clock_type=ClockType.ROS_TIME)
                for clock in clocks:
                    clock.set_ros_time_override(sim_time)
            ref = reference.cycle(stamp_ns * 1e-9, piston)
            commands.clear()
            controller.cycle_input(ref, piston, pressure, spool)
            u = commands[-1].u if commands else None
            # Lockstep: the command holds from t_k, as in the offline loop. Real time: from the first
            # sub-step boundary after it was ready, as a rig would apply it.
            switch = -(-(time.monotonic_ns() - boundary) // substep_ns) if realtime else 0
            sim.cycle_write(u, switch)
            if realtime and u is not None:
                # A command ready after the period ended acts from the next one: counted as all sub-steps.
                landed = min(switch, substeps)
                stats.landed[landed] = stats.landed.get(landed, 0) + 1
            stats.periods += 1
            stats.wall_s = time.monotonic() - begin
            if stats.periods % poll_every == 0:
                poll()
    except BaseException as err:
        stats.error = err
    finally:
        controller.command_sink = None
    return stats


def build_parser() -> argparse.ArgumentParser:
    """The command line (ROS arguments after ``--ros-args`` go to rclpy)."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Host several EH nodes in one process on one executor; with reference, controller and "
            "simulator together each period runs in a fixed order (read, update, write)."
        ),
        epilog="Node parameters as for each node's own console script: --ros-args --params-file F.",
    )
    parser.add_argument(
        "--nodes",
        default=",".join(sorted(CYCLE_NODES)),
        help=f"comma-separated subset of {', '.join(NODE_KINDS)} (default: reference,controller,simulator)",
    )
    parser.add_argument("--executor", choices=("events", "single"), default="events", help="rclpy executor")
    parser.add_argument(
        "--cycle-priority",
        type=int,
        default=CYCLE_PRIORITY,
        metavar="N",
        help=f"real time: SCHED_FIFO priority of the cycle thread when permitted (default {CYCLE_PRIORITY}, "
        "as ros2_control's update loop; 0: normal scheduling)",
    )
    parser.add_argument(
        "--thread-priority",
        type=int,
        default=THREAD_PRIORITY,
        metavar="N",
        help=f"real time: SCHED_FIFO priority of the process's other threads (DDS) when permitted, below the "
        f"cycle's (default {THREAD_PRIORITY}; 0: normal scheduling)",
    )
    parser.add_argument(
        "--ros2-control",
        type=Path,
        metavar="FILE",
        help="the plant is a ros2_control rig: its /joint_states and command topic as FILE maps them "
        "(eh_bringup.ros2_control; needs the controller, not the simulator)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``container`` (``ros2 run eh_bringup container``)."""
    args_in = list(sys.argv if argv is None else [PROG, *argv])
    try:
        plain = rclpy.utilities.remove_ros_args(args_in)
    except RuntimeError as err:  # rcl cannot parse the ROS arguments (-r __ns:=relative, -p x:={bad)
        print(f"{PROG}: {rcl_error_text(err)}", file=sys.stderr)
        return 2
    args = build_parser().parse_args(plain[1:])
    try:
        kinds = parse_nodes(args.nodes)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    cycle = set(kinds) >= CYCLE_NODES
    rig: Any = None
    if args.ros2_control is not None:
        from eh_bringup import ros2_control  # noqa: PLC0415 (loaded only for a ros2_control rig)

        try:
            if "controller" not in kinds or "simulator" in kinds:
                raise ParameterError("--ros2-control: needs the controller and no simulator in --nodes")
            rig = ros2_control.load(args.ros2_control)
        except ParameterError as err:
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return 2
    # The project's Fast DDS profile (no shared-memory ports; a user's own profile wins), as start_node.
    dds_profile_env(os.environ)
    init_ros(PROG, args_in, signal_handler_options=SignalHandlerOptions.NO)
    install_shutdown_signals()
    nodes: dict[str, Node] = {}
    try:
        for kind in kinds:
            nodes[kind] = _factory(kind, cycle, nodes, kinds, fed=rig is not None)()
            check_parameter_overrides(nodes[kind])  # an unknown parameter is an error, as in start_node
        if rig is not None:
            mapping, piston_area = rig
            nodes[ADAPTER] = ros2_control.Ros2ControlAdapter(mapping, piston_area, nodes["controller"])
    except (ParameterError, ParameterException, BagError, ValueError) as err:
        _abandon(nodes)
        print(f"{PROG}: {' '.join(str(err).split())}", file=sys.stderr)  # the reason last, one line
        return 2
    # Lifecycle nodes (the controller) are brought to active before the cycle starts.
    for kind, node in nodes.items():
        if hasattr(node, "trigger_configure") and not bring_up(node):
            _abandon(nodes)
            # The reason last, alone on its line (eh-bringup shows it as the run's last line).
            reason = getattr(node, "configure_error", "") or "see the log above"
            print(f"{PROG}: {kind}: configure/activate failed: {reason}", file=sys.stderr)
            return 1
    freeze_heap()
    return _spin(nodes, cycle, args.executor, args.cycle_priority, args.thread_priority)


def _abandon(nodes: dict[str, Node]) -> None:
    """A start that failed: close a recorder's bag (readable, with what it got: nothing to recover),
    destroy the nodes built so far, shut rclpy down."""
    recorder: Any = nodes.get("recorder")
    if recorder is not None:
        recorder.finish()
        print(f"{PROG}: bag {recorder.writer.folder} closed (the start failed)", file=sys.stderr)
    for node in nodes.values():
        node.destroy_node()
    rclpy.utilities.try_shutdown()


def _spin(
    nodes: dict[str, Node], cycle: bool, executor_kind: str, priority: int = 0, helper_priority: int = 0
) -> int:
    """Spin until SIGINT/SIGTERM/SIGHUP (or the lockstep run's end); stop the nodes in order."""
    sim: Any = nodes.get("simulator")
    clocks = take_over_clocks(nodes) if cycle and sim.mode == "lockstep" else []
    executor = make_executor(executor_kind)
    recorder: Any = nodes.get("recorder")
    for kind, node in nodes.items():
        if kind != "recorder":
            executor.add_node(node)
    stop = threading.Event()
    stop_recording = threading.Event()
    recording: threading.Thread | None = None
    if recorder is not None:
        from eh_bag.recorder_node import HOSTED_IDLE_SLEEP_S  # noqa: PLC0415 (loaded only with a recorder)

        recording = threading.Thread(
            target=recorder.run, args=(stop_recording, HOSTED_IDLE_SLEEP_S), name="eh_recorder"
        )
        recording.start()
    stats = CycleStats()
    thread: threading.Thread | None = None
    if cycle:
        if sim.mode == "realtime":
            sys.setswitchinterval(SWITCH_INTERVAL_S)

        def body() -> None:
            nonlocal stats
            if sim.mode == "realtime" and priority > 0:
                note = fifo_priorities(priority, helper_priority)
                print(f"{PROG}: cycle thread: {note}", file=sys.stderr, flush=True)
            stats = run_cycle(sim, nodes["reference"], nodes["controller"], stop, poll, clocks, start)

        def start() -> None:
            # The start gates counted the recorder's subscriptions; from now on it takes the loop's
            # messages at publication.
            if recorder is not None and (tapped := record_at_publication(recorder, nodes)):
                print(f"{PROG}: the recorder takes {', '.join(tapped)} at publication", file=sys.stderr)

        def poll() -> None:
            executor.spin_once(timeout_sec=0.0)

        thread = threading.Thread(target=body, name="eh_cycle", daemon=True)
        thread.start()
    code = 0
    try:
        while rclpy.utilities.ok() and not SHUTDOWN.is_set():
            if thread is None:
                executor.spin_once(timeout_sec=0.05)
            else:
                thread.join(timeout=0.05)  # the cycle thread polls the executor itself
            if thread is not None and not thread.is_alive():
                break
            if sim is not None and (sim.done or getattr(sim, "failed", False)):
                break
            if any(getattr(node, "failed", False) for node in nodes.values()):
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        if thread is not None:
            thread.join(timeout=5.0)
        if stats.error is not None:
            print(f"{PROG}: the cycle failed: {stats.error!r}", file=sys.stderr)
            code = 1
        if any(getattr(node, "failed", False) for node in nodes.values()):
            code = 1
        # The loop's end first (the simulator stops the plant), the controller last: its safe command
        # is the last one the valve sees.
        # The adapter after the controller: it sends the controller's last (safe) command to the rig.
        for kind in ("simulator", "reference", "controller", ADAPTER):
            if kind in nodes:
                executor.remove_node(nodes[kind])
                _finish(nodes[kind])
        if recorder is not None and recording is not None:
            code = max(code, _finish_recorder(recorder, recording, stop_recording))
        executor.shutdown()
        rclpy.utilities.try_shutdown()
    if cycle:
        print(
            f"{PROG}: {stats.periods} periods in {stats.wall_s:.2f} s "
            f"({stats.periods * sim.period_ns * 1e-9 / max(stats.wall_s, 1e-9):.2f}x real time), "
            f"{stats.late_periods} late in {stats.late_bursts} wake-ups "
            f"(at most {stats.longest_burst} at once), worst wake-up "
            f"{stats.worst_wake_late_s * 1e3:.2f} ms late",
            file=sys.stderr,
        )
        if stats.bursts:
            shown = ", ".join(f"{missed} at period {index}" for index, missed in stats.bursts)
            print(f"{PROG}: late wake-ups (periods missed): {shown}", file=sys.stderr)
        if stats.landed:
            shown = ", ".join(f"{step}: {count}" for step, count in sorted(stats.landed.items()))
            print(
                f"{PROG}: commands acting from sub-step (of {sim.substeps} per period): {shown}",
                file=sys.stderr,
            )
    return code


def _finish_recorder(recorder: Any, thread: threading.Thread, stop: threading.Event) -> int:
    """Stop the recorder's take loop, take what is still waiting, close the bag; 1 if writing failed."""
    stop.set()
    thread.join()
    while recorder.drain():
        pass
    recorder.finish()
    print(f"{PROG}: bag {recorder.writer.folder} closed\n{recorder.summary()}", file=sys.stderr)
    failed = recorder.failure is not None
    if failed:
        print(f"{PROG}: writing {recorder.writer.folder} failed: {recorder.failure}", file=sys.stderr)
    recorder.destroy_node()
    return int(failed)


FINAL_DIAGNOSTICS_TIMEOUT_S = 0.5
"""How long a stopping node waits for its last /diagnostics report to be acknowledged [s]."""
MONITOR_MATCH_TIMEOUT_S = 3.5
"""Under eh-bringup: how long a stopping node waits for the bringup's monitor to match [s]."""


def _final_diagnostics(node: Node) -> None:
    """One last /diagnostics report of ``node``, acknowledged (bounded) before the node goes.

    A composed lockstep run of a second of sim time lasts a fraction of a second of wall time, and
    the reports on its timers may never reach a listener that matched late (the bringup's monitor
    got none in one loaded run); the last one, with the run's totals, must.
    """
    publish = getattr(node, "publish_diagnostics", None) or getattr(node, "_publish_diagnostics", None)
    publisher = getattr(node, "_pub_diag", None)
    if publish is None or publisher is None:
        return
    try:
        if os.environ.get(PARENT_PID_ENV):
            # Started by eh-bringup, whose monitor listens: wait for it to have matched (Fast DDS
            # announces a participant again every 3 s when the first announcements were missed).
            end = time.monotonic() + MONITOR_MATCH_TIMEOUT_S
            while publisher.get_subscription_count() < 1 and time.monotonic() < end:
                time.sleep(0.01)
        publish()
        publisher.wait_for_all_acked(Duration(nanoseconds=round(FINAL_DIAGNOSTICS_TIMEOUT_S * 1e9)))
    except Exception as err:  # the stop path goes on whatever the report does
        print(f"{PROG}: {node.get_name()}: last /diagnostics report failed: {err!r}", file=sys.stderr)


def _finish(node: Node) -> None:
    """What the node's own console script does at its end (the controller writes its log), after its
    last /diagnostics report."""
    write_log = getattr(node, "write_log", None)
    try:
        _final_diagnostics(node)
        node.destroy_node()
    finally:
        if write_log is not None:
            write_log()


if __name__ == "__main__":
    sys.exit(main())
