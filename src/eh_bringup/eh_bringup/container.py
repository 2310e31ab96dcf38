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
from typing import TYPE_CHECKING

import rclpy
import rclpy.utilities
from rclpy.clock import ROSClock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from eh_bag.storage import BagError
from eh_msgs_py.interfaces import CycleController, Hardware, HostedNode, ReferenceSource
from eh_msgs_py.params import ParameterError
from eh_msgs_py.runtime.environment import dds_profile_env
from eh_msgs_py.runtime.heap import freeze_heap
from eh_msgs_py.runtime.scheduling import HELPER_PRIORITY_BELOW, fifo_priorities
from eh_msgs_py.runtime.signals import PARENT_PID_ENV, SHUTDOWN, install_shutdown_signals
from eh_msgs_py.runtime.spinning import make_executor
from eh_msgs_py.runtime.startup import bring_up, check_parameter_overrides, init_ros, rcl_error_text

if TYPE_CHECKING:
    from eh_bag.recorder_node import Recorder
    from eh_msgs_py.ros2_control import Ros2ControlMap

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


@dataclass
class Hosted:
    """The nodes of one container: each by its kind as rclpy's Node (the executor, parameters, the
    end), the loop's nodes as the interfaces the cycle and the stop use, the recorder and the
    ros2_control adapter as themselves."""

    nodes: dict[str, Node] = field(default_factory=dict)
    """Every node, by kind, in construction order."""
    loop: dict[str, HostedNode] = field(default_factory=dict)
    """The nodes that are HostedNode (all but the recorder), by kind."""
    hardware: Hardware | None = None
    reference: ReferenceSource | None = None
    controller: CycleController | None = None
    recorder: Recorder | None = None


def _build(kind: str, hosted: Hosted, kinds: Sequence[str], cycle: bool, fed: bool = False) -> None:
    """Build ``kind`` into ``hosted``: driven by the cycle (``cycle``), or, for a reference and a controller
    without the simulator, the reference sampled by the controller at each sensor sample directly;
    ``fed``: the controller's sensor inputs handed over by the ros2_control adapter."""
    # The node packages are imported only when asked for, so a container of two loads no third.
    node: Node
    if kind == "recorder":
        from eh_bag.recorder_node import Recorder  # noqa: PLC0415

        node = hosted.recorder = Recorder()
    elif kind == "reference":
        from eh_reference.node import ReferenceNode  # noqa: PLC0415

        # With the controller here, the cycle or the controller samples it: no subscription or timer.
        node = reference = ReferenceNode(cycle=cycle or "controller" in kinds)
        hosted.loop[kind] = hosted.reference = reference
    elif kind == "controller":
        from eh_controller.node import ControllerNode  # noqa: PLC0415

        paired = hosted.reference is not None and not cycle
        source = hosted.reference.sample if hosted.reference is not None and paired else None
        node = controller = ControllerNode(cycle=cycle, reference_source=source, fed=fed)
        hosted.loop[kind] = hosted.controller = controller
    elif kind == "simulator":
        from eh_plant_sim.node import PlantSimNode  # noqa: PLC0415

        node = simulator = PlantSimNode(cycle=cycle)
        hosted.loop[kind] = hosted.hardware = simulator
    else:
        raise ValueError(f"--nodes: {kind!r} is not one of {', '.join(NODE_KINDS)}")
    hosted.nodes[kind] = node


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


def take_clocks(followers: Sequence[HostedNode | Recorder]) -> list[ROSClock]:
    """Lockstep with the cycle: the ROS clocks of the simulator's followers in this process, set by the
    cycle at each sample instead of by their /clock subscriptions (each node's ``take_clock``, which
    destroys its subscription; :func:`eh_msgs_py.hosted.release_clock`)."""
    return [clock for node in followers if isinstance(clock := node.take_clock(), ROSClock)]


def record_at_publication(recorder: Recorder, nodes: dict[str, Node]) -> list[str]:
    """Hand the hosted recorder the messages of this process's publishers at publication
    (:meth:`eh_bag.recorder_node.Recorder.record_from`), for each recorded topic that one node here
    publishes; the names of those topics. The others (/diagnostics, a topic published here by no node
    or by several) stay subscribed over DDS."""
    owners: dict[str, list[tuple[Node, Publisher]]] = {}
    for kind, node in nodes.items():
        if kind != "recorder":
            for publisher in node.publishers:
                owners.setdefault(publisher.topic_name, []).append((node, publisher))
    return [name for name, found in owners.items() if len(found) == 1 and recorder.record_from(*found[0])]


def run_cycle(
    hardware: Hardware,
    reference: ReferenceSource,
    controller: CycleController,
    stop: threading.Event,
    poll: Callable[[], None] = lambda: None,
    clocks: Sequence[ROSClock] = (),
    on_start: Callable[[], None] = lambda: None,
) -> CycleStats:
    """Drive the three nodes, one period after another, until ``stop`` or the hardware is done.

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
    :func:`take_clocks`) are set to each sample's stamp right after the read.
    ``on_start`` runs once the start gates opened, before the first period.
    """
    stats = CycleStats()
    realtime = hardware.mode == "realtime"
    poll_every = POLL_EVERY_PERIODS if realtime else POLL_EVERY_PERIODS_LOCKSTEP
    period_ns = int(hardware.period_ns)
    substeps = int(hardware.substeps)
    substep_ns = max(period_ns // substeps, 1)
    try:
        while not (hardware.started and reference.started):
            if stop.is_set() or hardware.done:
                return stats
            poll()
            time.sleep(0.001)
        on_start()
        if realtime:
            hardware.restart_schedule()  # the start-up (bring-up, heap freeze) is not late periods
        begin = time.monotonic()
        while not stop.is_set() and not hardware.done:
            boundary = int(hardware.now_ns())
            if realtime:
                now = _sleep_until(boundary, stop)
                missed = 0
                while now - boundary >= period_ns and not hardware.done:
                    hardware.write(None, 0, late=True)
                    missed += 1
                    boundary += period_ns
                if missed:
                    stats.late_periods += missed
                    stats.late_bursts += 1
                    stats.longest_burst = max(stats.longest_burst, missed)
                    if len(stats.bursts) < 20:
                        stats.bursts.append((stats.periods, missed))
                stats.worst_wake_late_s = max(stats.worst_wake_late_s, (now - boundary) * 1e-9)
            piston, pressure, spool = hardware.read()
            # boundary: the steady-clock deadline; the sample's stamp (ROS time) is stamp_ns().
            stamp_ns = int(hardware.stamp_ns())
            if clocks:
                sim_time = Time(nanoseconds=stamp_ns, clock_type=ClockType.ROS_TIME)
                for clock in clocks:
                    clock.set_ros_time_override(sim_time)
            ref = reference.sample(stamp_ns * 1e-9, piston)
            command = controller.update(ref, piston, pressure, spool)
            u = command.u if command is not None else None
            # Lockstep: the command holds from t_k, as in the offline loop. Real time: from the first
            # sub-step boundary after it was ready, as a rig would apply it.
            switch = -(-(time.monotonic_ns() - boundary) // substep_ns) if realtime else 0
            hardware.write(u, switch)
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
    rig: tuple[Ros2ControlMap, float] | None = None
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
    hosted = Hosted()
    try:
        for kind in kinds:
            _build(kind, hosted, kinds, cycle, fed=rig is not None)
            check_parameter_overrides(
                hosted.nodes[kind]
            )  # an unknown parameter is an error, as in start_node
        if rig is not None:
            from eh_bringup.ros2_control import Ros2ControlAdapter  # noqa: PLC0415
            from eh_controller.node import ControllerNode  # noqa: PLC0415

            mapping, piston_area = rig
            controller = hosted.nodes["controller"]
            assert isinstance(controller, ControllerNode)
            adapter = Ros2ControlAdapter(mapping, piston_area, controller)
            hosted.nodes[ADAPTER] = hosted.loop[ADAPTER] = adapter
    except (ParameterError, ParameterException, BagError, ValueError) as err:
        _abandon(hosted)
        print(f"{PROG}: {' '.join(str(err).split())}", file=sys.stderr)  # the reason last, one line
        return 2
    # Lifecycle nodes (all but the recorder and the adapter) are brought to active before the cycle starts.
    for kind, node in hosted.nodes.items():
        if isinstance(node, LifecycleNode) and not bring_up(node):
            _abandon(hosted)
            # The reason last, alone on its line (eh-bringup shows it as the run's last line).
            reason = hosted.loop[kind].configure_error or "see the log above"
            print(f"{PROG}: {kind}: configure/activate failed: {reason}", file=sys.stderr)
            return 1
    freeze_heap()
    return _spin(hosted, cycle, args.executor, args.cycle_priority, args.thread_priority)


def _abandon(hosted: Hosted) -> None:
    """A start that failed: close a recorder's bag (readable, with what it got: nothing to recover),
    destroy the nodes built so far, shut rclpy down."""
    if hosted.recorder is not None:
        hosted.recorder.finish()
        print(f"{PROG}: bag {hosted.recorder.writer.folder} closed (the start failed)", file=sys.stderr)
    for node in hosted.nodes.values():
        _destroy(node)
    rclpy.utilities.try_shutdown()


def _destroy(node: Node) -> None:
    """``node.destroy_node()`` (rclpy's Node.destroy_node is not annotated; the nodes here override it)."""
    node.destroy_node()  # type: ignore[no-untyped-call, unused-ignore]


STOP_ORDER = ("simulator", "reference", "controller", ADAPTER)
"""The loop's end first (the simulator stops the plant), the controller last: its safe command is the last
one the valve sees; the adapter after the controller: it sends the controller's last (safe) command to
the rig. The recorder after all of them (:meth:`Run.stop`)."""


class Run:
    """One run of a container's nodes: the executor, the recorder's take loop (a thread), the cycle (a
    thread) when reference, controller and simulator are all here; :meth:`wait` until the end, then
    :meth:`stop` in order."""

    def __init__(
        self, hosted: Hosted, cycle: bool, executor_kind: str, priority: int = 0, helper_priority: int = 0
    ) -> None:
        self.hosted = hosted
        self.hardware = hosted.hardware if cycle else None
        self.priority = priority
        self.helper_priority = helper_priority
        self.clocks: list[ROSClock] = []
        if self.hardware is not None and self.hardware.mode == "lockstep":
            followers: list[HostedNode | Recorder] = [
                node for kind, node in hosted.loop.items() if kind != "simulator"
            ]
            self.clocks = take_clocks(followers + ([hosted.recorder] if hosted.recorder is not None else []))
        self.executor = make_executor(executor_kind)
        for kind, node in hosted.nodes.items():
            if kind != "recorder":
                self.executor.add_node(node)
        self.stop_event = threading.Event()
        self.stop_recording = threading.Event()
        self.recording: threading.Thread | None = None
        self.stats = CycleStats()
        self.thread: threading.Thread | None = None

    def start(self) -> None:
        """The recorder's take loop, then the cycle's thread."""
        if self.hosted.recorder is not None:
            from eh_bag.recorder_node import HOSTED_IDLE_SLEEP_S  # noqa: PLC0415 (loaded only with a recorder)

            self.recording = threading.Thread(
                target=self.hosted.recorder.run,
                args=(self.stop_recording, HOSTED_IDLE_SLEEP_S),
                name="eh_recorder",
            )
            self.recording.start()
        if self.hardware is not None:
            if self.hardware.mode == "realtime":
                sys.setswitchinterval(SWITCH_INTERVAL_S)
            self.thread = threading.Thread(target=self._cycle, name="eh_cycle", daemon=True)
            self.thread.start()

    def _cycle(self) -> None:
        """The cycle thread's body."""
        hosted = self.hosted
        assert self.hardware is not None
        assert hosted.reference is not None
        assert hosted.controller is not None
        if self.hardware.mode == "realtime" and self.priority > 0:
            note = fifo_priorities(self.priority, self.helper_priority)
            print(f"{PROG}: cycle thread: {note}", file=sys.stderr, flush=True)
        self.stats = run_cycle(
            self.hardware,
            hosted.reference,
            hosted.controller,
            self.stop_event,
            self._poll,
            self.clocks,
            self._on_start,
        )

    def _on_start(self) -> None:
        # The start gates counted the recorder's subscriptions; from now on it takes the loop's messages
        # at publication.
        recorder = self.hosted.recorder
        if recorder is not None and (tapped := record_at_publication(recorder, self.hosted.nodes)):
            print(f"{PROG}: the recorder takes {', '.join(tapped)} at publication", file=sys.stderr)

    def _poll(self) -> None:
        self.executor.spin_once(timeout_sec=0.0)

    def _ended(self) -> bool:
        """The cycle's thread ended, the hardware is done, or a node failed."""
        if self.thread is not None and not self.thread.is_alive():
            return True
        sim = self.hosted.hardware
        if sim is not None and sim.done:
            return True
        return any(node.failed for node in self.hosted.loop.values())

    def wait(self) -> None:
        """Spin (or, with the cycle, wait for its thread, which polls the executor itself) until
        SIGINT/SIGTERM/SIGHUP or the end of the run."""
        while rclpy.utilities.ok() and not SHUTDOWN.is_set():
            if self.thread is None:
                self.executor.spin_once(timeout_sec=0.05)
            else:
                self.thread.join(timeout=0.05)
            if self._ended():
                break

    def stop(self) -> int:
        """Stop the cycle, then the nodes in :data:`STOP_ORDER`, then the recorder; the exit status."""
        self.stop_event.set()
        if self.thread is not None:
            self.thread.join(timeout=5.0)
        code = 0
        if self.stats.error is not None:
            print(f"{PROG}: the cycle failed: {self.stats.error!r}", file=sys.stderr)
            code = 1
        if any(node.failed for node in self.hosted.loop.values()):
            code = 1
        for kind in STOP_ORDER:
            if kind in self.hosted.nodes:
                self.executor.remove_node(self.hosted.nodes[kind])
                _finish(self.hosted.nodes[kind], self.hosted.loop[kind])
        recorder = self.hosted.recorder
        if recorder is not None and self.recording is not None:
            code = max(code, _finish_recorder(recorder, self.recording, self.stop_recording))
        self.executor.shutdown()
        rclpy.utilities.try_shutdown()
        return code

    def print_summary(self) -> None:
        """The cycle's figures (periods, speed, late wake-ups, where commands landed) on stderr."""
        if self.hardware is None:
            return
        stats = self.stats
        print(
            f"{PROG}: {stats.periods} periods in {stats.wall_s:.2f} s "
            f"({stats.periods * self.hardware.period_ns * 1e-9 / max(stats.wall_s, 1e-9):.2f}x real time), "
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
                f"{PROG}: commands acting from sub-step (of {self.hardware.substeps} per period): {shown}",
                file=sys.stderr,
            )


def _spin(
    hosted: Hosted, cycle: bool, executor_kind: str, priority: int = 0, helper_priority: int = 0
) -> int:
    """Run until SIGINT/SIGTERM/SIGHUP (or the lockstep run's end); stop the nodes in order."""
    run = Run(hosted, cycle, executor_kind, priority, helper_priority)
    code = 0
    try:
        run.start()
        run.wait()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        code = run.stop()
    run.print_summary()
    return code


def _finish_recorder(recorder: Recorder, thread: threading.Thread, stop: threading.Event) -> int:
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
    _destroy(recorder)
    return int(failed)


MONITOR_MATCH_TIMEOUT_S = 3.5
"""Under eh-bringup: how long a stopping node waits for the bringup's monitor to match [s]."""


def _final_report(node: Node, hosted: HostedNode) -> None:
    """One last /diagnostics report of the node, acknowledged (bounded) before the node goes
    (:meth:`HostedNode.final_report`). Started by eh-bringup, whose monitor listens, it first waits for
    the monitor to have matched (Fast DDS announces a participant again every 3 s when the first
    announcements were missed)."""
    wait_s = MONITOR_MATCH_TIMEOUT_S if os.environ.get(PARENT_PID_ENV) else 0.0
    try:
        hosted.final_report(wait_s)
    except Exception as err:  # the stop path goes on whatever the report does
        print(f"{PROG}: {node.get_name()}: last /diagnostics report failed: {err!r}", file=sys.stderr)


def _finish(node: Node, hosted: HostedNode) -> None:
    """What the node's own console script does at its end (the controller writes its log), after its
    last /diagnostics report (``node`` and ``hosted``: one node, as rclpy's Node and as HostedNode)."""
    try:
        _final_report(node, hosted)
        _destroy(node)
    finally:
        hosted.finish()


if __name__ == "__main__":
    sys.exit(main())
