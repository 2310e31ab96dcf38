"""How the stack's nodes are spun: executor choice, steady clock, GC and scheduling control.

Shared by the three nodes (which never import each other) and the
benchmarks, so that the options a benchmark measures are exactly the ones a
node offers as parameters:

- ``executor``: ``events`` (rclpy.experimental.EventsExecutor, the C++
  event queue: far less Python work per callback) or ``single``
  (SingleThreadedExecutor, rclpy's default);
- ``gc_mode``: ``default``, ``freeze`` (gc.freeze() after start-up so the
  collector never rescans the long-lived objects) or ``disable``;
- ``fifo_priority``: SCHED_FIFO priority (0 = leave the scheduler alone);
  applied only when the process is permitted, otherwise logged and skipped;
- ``cpus``: CPU affinity of every thread of the process, e.g. ``"1"`` or
  ``"0,2-3"`` (empty: leave it alone); see :func:`set_cpu_affinity`;
- ``cpu_latency_us``: the CPUs' wake-up latency the kernel may allow while
  the process lives (Linux PM QoS, ``/dev/cpu_dma_latency``, as cyclictest
  holds it); 0 keeps idle CPUs polling instead of halting, -1 leaves the
  system's; see :func:`hold_cpu_latency`.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import rclpy
import rclpy.utilities
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from eh_msgs_py.params import ParameterError, check_known_parameters
from eh_msgs_py.rosenv import dds_profile_env

NodeT = TypeVar("NodeT", bound=Node)

EXECUTORS = ("events", "single")
GC_MODES = ("default", "freeze", "disable")


SHUTDOWN = threading.Event()
"""Set by SIGINT/SIGTERM (see :func:`install_shutdown_signals`); the spin loops stop when it is."""


_signalled = False


def _interrupt(signum: int, frame: object) -> None:
    """Set :data:`SHUTDOWN` once; a signal that comes again returns at once.

    Only a flag: raising here would abort whichever callback is running. The guard matters:
    Python runs a second handler inside the first, and ``Event.set`` holds the event's lock
    (not reentrant), so a stop signal arriving during the first ``set`` deadlocked the main
    thread for good. That happens: ``PR_SET_PDEATHSIG`` fires each time the parent's thread
    that owns the child exits, and a killed multi-threaded supervisor hands the child on from
    thread to thread (measured: 8 nested handlers in a container left running after
    ``eh-bringup`` was SIGKILLed, 2 of 8 kills under a CPU hog; tests/test_ros_container.py).
    """
    global _signalled  # noqa: PLW0603 - the guard must be checkable without a lock
    if _signalled:
        return
    _signalled = True
    SHUTDOWN.set()


PARENT_PID_ENV = "EH_PARENT_PID"
"""Set by a supervisor (``eh_bringup.processes``) in a child's environment: the child stops when it dies."""
_PR_SET_PDEATHSIG = 1


def install_shutdown_signals() -> None:
    """SIGINT, SIGTERM and SIGHUP set :data:`SHUTDOWN`; the spin loops then finish the node cleanly.

    Set explicitly because a process started in the background by a shell
    inherits SIGINT ignored, and ``ros2 launch`` escalates to SIGTERM; SIGHUP
    is what a node run in a dropped terminal gets. Then :func:`stop_with_parent`.
    """
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _interrupt)
    stop_with_parent()


def stop_with_parent() -> None:
    """SIGTERM this process when the supervisor named by ``EH_PARENT_PID`` dies, however it dies.

    ``prctl(PR_SET_PDEATHSIG)``: the kernel signals the child when its parent
    exits, also on SIGKILL, where the parent cannot stop anything itself. The
    SIGTERM then takes the clean path (the controller's last command is the
    safe command, the recorder closes its bag). A parent that died before
    the call (the child already re-parented) is caught by comparing
    ``getppid()``. Without the variable (``ros2 run``, ``ros2 launch``,
    systemd) nothing changes.
    """
    expected = os.environ.get(PARENT_PID_ENV, "")
    if not expected.isdigit() or not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) != 0:
        return
    if os.getppid() != int(expected):
        os.kill(os.getpid(), signal.SIGTERM)


def check_parameter_overrides(node: Node) -> None:
    """ParameterError naming node and parameter for every override the node has not declared.

    The overrides are what ``--ros-args --params-file F`` / ``-p`` gave this
    node (its own section, ``/**``, and global ``-p``); rclpy ignores the
    ones the node never declares. Call after every declaration (a lifecycle
    node that declares in ``on_configure`` calls it there); ``use_sim_time``
    and ``qos_overrides.*`` are always accepted.
    """
    overrides = getattr(node, "_parameter_overrides", {})  # rclpy has no public accessor
    declared = node.list_parameters([], 0).names
    check_known_parameters(node.get_name(), overrides, declared)


def freeze_heap() -> None:
    """Collect once, then move every object alive now out of the collector's reach (``gc.freeze``).

    Call when the nodes are built, before the loop starts: a full (generation 2)
    collection walks every tracked object, and the imports (rclpy, numpy, numba,
    llvmlite) leave hundreds of thousands. Measured in the container's cycle:
    generation-2 collections of 173, 103 and 83 ms in 30 s, each a late burst
    of that many periods (the cycle thread under SCHED_FIFO waited for nothing
    else). Collections of what the loop allocates later stay short.
    """
    gc.collect()
    gc.freeze()


def init_ros(program: str, args: Sequence[str], **options: Any) -> None:
    """``rclpy.init(args, **options)``; a command line rcl cannot parse (``-p name:={bad``, ``-r
    __ns:=relative``) is a user error: one line ``program: reason`` on stderr and exit status 2."""
    try:
        rclpy.init(args=list(args), **options)
    except RuntimeError as err:  # rclpy's RCLError
        text = str(err)
        if "parse" not in text:
            raise
        print(f"{program}: {rcl_error_text(err)}", file=sys.stderr)
        sys.exit(2)


def rcl_error_text(err: Exception) -> str:
    """An rcl error in one line, without where in rcl's C sources it was raised."""
    text = re.sub(r",? at /\S+:\d+", "", " ".join(str(err).split()))
    for prefix in ("failed to initialize rcl: ", "Failed to parse ROS arguments: "):
        text = text.removeprefix(prefix)
    return text


def start_node(factory: Callable[[], NodeT], program: str, args: Sequence[str] | None = None) -> NodeT:
    """rclpy.init with the project's signal handling, then construct the node.

    rclpy's own SIGINT handler is off: SIGINT/SIGTERM only set
    :data:`SHUTDOWN`, so shutdown happens after the last callback instead of
    under it. A :class:`ParameterError` from the node's parameters, a value
    rclpy refuses at declaration (outside the declared range, wrong type),
    or a parameter given for the node that it does not declare
    (:func:`check_parameter_overrides`) is a user error: one line
    ``program: reason`` on stderr and exit status 2.

    The project's Fast DDS profile goes into ``os.environ`` first (unless one
    is named there already, :func:`eh_msgs_py.rosenv.dds_profile_env`), so a
    node started by ``ros2 run`` gets it too.
    """
    dds_profile_env(os.environ)
    init_ros(program, args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    install_shutdown_signals()
    node: NodeT | None = None
    try:
        node = factory()
        check_parameter_overrides(node)
        freeze_heap()
        return node
    except (ParameterError, ParameterException) as err:
        # ParameterException: rclpy refused a value at declaration (out of range, wrong type).
        print(f"{program}: {' '.join(str(err).split())}", file=sys.stderr)
        if node is not None:
            node.destroy_node()
        rclpy.utilities.try_shutdown()
        sys.exit(2)


def steady_clock() -> Clock:
    """A ROS clock on the steady (monotonic) time base, for timers immune to system-time jumps."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def steady_now() -> float:
    """Steady-clock time [s]; the same base (CLOCK_MONOTONIC) as :func:`steady_clock`.

    For deadlines, periods and ages only: it is never a message stamp (stamps are ROS time,
    :func:`ros_now`).
    """
    return time.monotonic_ns() * 1e-9


def bring_up(node: Any) -> bool:
    """Configure and activate a lifecycle node (``trigger_configure``, ``trigger_activate``), as the
    console scripts do unless ``autostart`` is false; False (logged) when a transition failed."""
    from rclpy.lifecycle import TransitionCallbackReturn  # noqa: PLC0415

    for name in ("configure", "activate"):
        if getattr(node, f"trigger_{name}")() != TransitionCallbackReturn.SUCCESS:
            node.get_logger().error(f"{name} failed")
            return False
    return True


def ros_now(node: Node) -> float:
    """The node's ROS time [s] (``node.get_clock().now()``: the system clock, or /clock with
    ``use_sim_time``): what a stamp carries."""
    return node.get_clock().now().nanoseconds * 1e-9


def make_executor(kind: str) -> Executor:
    """The executor named ``kind`` (one of EXECUTORS)."""
    if kind == "events":
        from rclpy.experimental.events_executor import (  # noqa: PLC0415 - experimental, load on demand
            EventsExecutor,
        )

        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    raise ValueError(f"executor: {kind!r} is not one of {', '.join(EXECUTORS)}")


CPU_LATENCY_DEVICE = Path("/dev/cpu_dma_latency")
_CPU_LATENCY_REQUEST: list[int] = []
"""The open file of this process's PM QoS request, if any (the kernel drops it when the process ends)."""


def hold_cpu_latency(microseconds: int, device: Path = CPU_LATENCY_DEVICE) -> str:
    """Ask the kernel to keep every CPU's wake-up latency at or below ``microseconds`` while this
    process lives (negative: leave the system alone); a note for the log. A refusal only warns.

    Linux's PM QoS CPU latency request: the file stays open and holds the value (32-bit), as
    cyclictest and most real-time setups do. With 0 the idle CPUs poll instead of halting. Why:
    on this project's 2-core VM (cpuidle haltpoll, guest polling off) a SCHED_FIFO thread woken
    every 1 ms was p99 0.19-0.21 ms and p99.9 1.1-1.6 ms late from an idle CPU, and p99
    0.03-0.09 ms, p99.9 0.14-0.31 ms with the request held (15 s x 3 rounds alternating); the loop's
    late periods come from such wake-ups. The price is power: idle CPUs spin. On the rig use a
    value the controller's timing tolerates (docs/deployment.md); the request needs write access to
    the device (root, or a udev rule for the service's user). A second call replaces the value.
    """
    if microseconds < 0:
        return ""
    try:
        fd = os.open(device, os.O_WRONLY)
        os.write(fd, int(microseconds).to_bytes(4, sys.byteorder, signed=True))
    except OSError as err:
        return f"CPU latency {microseconds} us not permitted ({err.strerror or err}), the system's kept"
    while _CPU_LATENCY_REQUEST:
        os.close(_CPU_LATENCY_REQUEST.pop())
    _CPU_LATENCY_REQUEST.append(fd)
    return f"CPU latency held at {microseconds} us"


def apply_process_tuning(gc_mode: str, fifo_priority: int, cpu_latency_us: int = -1) -> list[str]:
    """Apply the GC mode, the SCHED_FIFO priority and the CPU latency request (:func:`hold_cpu_latency`;
    negative: none); return what was done (for the log)."""
    notes: list[str] = []
    if gc_mode == "freeze":
        gc.collect()
        gc.freeze()
        notes.append("gc frozen")
    elif gc_mode == "disable":
        gc.collect()
        gc.disable()
        notes.append("gc disabled")
    elif gc_mode != "default":
        raise ValueError(f"gc_mode: {gc_mode!r} is not one of {', '.join(GC_MODES)}")
    if fifo_priority > 0:
        notes.append(fifo_priorities(fifo_priority, max(fifo_priority - HELPER_PRIORITY_BELOW, 1)))
    if latency := hold_cpu_latency(cpu_latency_us):
        notes.append(latency)
    return notes


HELPER_PRIORITY_BELOW = 5
"""The process's other threads (DDS) run this far below a SCHED_FIFO loop thread (fifo_priorities)."""


def fifo_priorities(priority: int, others: int = 0) -> str:
    """SCHED_FIFO ``priority`` for the calling thread and ``others`` for every other thread of the
    process now (0: leave them; threads they start later inherit theirs); a note for the log. A
    refusal only warns: the loop runs on under normal scheduling, as ros2_control's does.

    The loop thread publishes through DDS: a DDS thread at normal priority holding a lock the
    publish needs, preempted by an ordinary busy process, would hold the SCHED_FIFO loop up (a
    priority inversion); below the loop's priority they never preempt it.
    """
    try:
        if others > 0:
            for task in Path("/proc/self/task").iterdir():
                with contextlib.suppress(ProcessLookupError, FileNotFoundError):
                    os.sched_setscheduler(int(task.name), os.SCHED_FIFO, os.sched_param(others))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        return f"SCHED_FIFO {priority} not permitted ({err.strerror or err}), normal scheduling kept"
    return f"SCHED_FIFO priority {priority}" + (f", the other threads {others}" if others > 0 else "")


def parse_cpus(text: str) -> set[int]:
    """``"1"``, ``"0,2-3"`` -> a set of CPU numbers (empty text: empty set); ValueError with the reason."""
    cpus: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        low, dash, high = part.partition("-")
        try:
            first, last = int(low), int(high if dash else low)
        except ValueError:
            raise ValueError(f"cpus: {text!r} is not a list like '1' or '0,2-3'") from None
        if first < 0 or last < first:
            raise ValueError(f"cpus: {part!r} is not a valid CPU range")
        cpus.update(range(first, last + 1))
    available = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else cpus
    if cpus and not cpus & available:
        raise ValueError(
            f"cpus: none of {sorted(cpus)} is available (this process may use {sorted(available)})"
        )
    return cpus


def set_cpu_affinity(text: str) -> str:
    """Pin every thread of this process (the DDS threads too) to the CPUs ``text``; a note for the log.

    Pinning the controller to a CPU of its own and the other processes to
    the rest is the user-space half of core isolation (``isolcpus`` /
    cpusets on a real rig keep the kernel's own work off it too). Threads
    started later inherit the affinity of the thread that starts them.
    """
    cpus = parse_cpus(text)
    if not cpus:
        return ""
    for task in Path("/proc/self/task").iterdir():
        try:
            os.sched_setaffinity(int(task.name), cpus)
        except (ProcessLookupError, FileNotFoundError):
            continue  # the thread ended meanwhile
    return f"all threads on CPU {','.join(str(c) for c in sorted(cpus))}"


def spin_until(node: Node, executor: Executor, done: Callable[[], bool], poll: float = 0.1) -> None:
    """Spin ``node`` until ``done()`` or shutdown (SIGINT); always destroys the node.

    Shuts the default context down when this call initialised nothing else.
    """
    executor.add_node(node)
    try:
        while rclpy.utilities.ok() and not done() and not SHUTDOWN.is_set():
            executor.spin_once(timeout_sec=poll)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        if rclpy.utilities.ok():
            rclpy.utilities.try_shutdown()


__all__ = [
    "EXECUTORS",
    "GC_MODES",
    "SHUTDOWN",
    "apply_process_tuning",
    "bring_up",
    "check_parameter_overrides",
    "hold_cpu_latency",
    "init_ros",
    "install_shutdown_signals",
    "make_executor",
    "parse_cpus",
    "rcl_error_text",
    "ros_now",
    "set_cpu_affinity",
    "spin_until",
    "steady_clock",
    "steady_now",
]


class SubscriberGate:
    """Lockstep start: wait until each publisher has its subscribers, then a settle time.

    ``get_subscription_count()`` only shows the publisher's side of the
    match; the settle time gives the subscribers' side time to match this
    writer too, so the first sample is not lost on the way to a recorder.
    """

    WAIT = "wait"
    OPEN = "open"
    TIMED_OUT = "timed out"

    def __init__(self, required: Sequence[tuple[Publisher, int]], settle_s: float, timeout_s: float) -> None:
        self._required = list(required)
        self._settle = settle_s
        self._timeout = timeout_s
        self._begin = time.monotonic()
        self._matched_at: float | None = None

    def poll(self, logger: RcutilsLogger) -> str:
        """Check the counts once (call from a timer); logs progress, returns WAIT, OPEN or TIMED_OUT."""
        now = time.monotonic()
        missing = [
            f"{pub.topic_name} {pub.get_subscription_count()}/{need}"
            for pub, need in self._required
            if pub.get_subscription_count() < need
        ]
        if missing:
            self._matched_at = None
            if now - self._begin > self._timeout:
                logger.error(
                    f"gave up after {self._timeout:g} s waiting for subscribers: {', '.join(missing)}"
                )
                return self.TIMED_OUT
            logger.info(f"waiting for subscribers: {', '.join(missing)}", throttle_duration_sec=1.0)
            return self.WAIT
        if self._matched_at is None:
            self._matched_at = now
        if now - self._matched_at < self._settle:
            return self.WAIT
        logger.info(f"subscribers matched after {now - self._begin:.2f} s; starting")
        return self.OPEN
