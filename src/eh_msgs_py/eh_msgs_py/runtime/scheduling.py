"""SCHED_FIFO priorities and CPU affinity of a process's threads, and the tuning a node applies at start."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from eh_msgs_py.runtime.heap import apply_gc_mode
from eh_msgs_py.runtime.latency import hold_cpu_latency


def apply_process_tuning(gc_mode: str, fifo_priority: int, cpu_latency_us: int = -1) -> list[str]:
    """Apply the GC mode (:func:`~eh_msgs_py.runtime.heap.apply_gc_mode`), the SCHED_FIFO priority and the
    CPU latency request (:func:`~eh_msgs_py.runtime.latency.hold_cpu_latency`; negative: none); return what
    was done (for the log)."""
    notes: list[str] = []
    if gc := apply_gc_mode(gc_mode):
        notes.append(gc)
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


def fifo_all_threads(priority: int) -> str:
    """Put every thread of this process (DDS receive threads included) under SCHED_FIFO ``priority``.

    A starved recorder loses samples: a reliable publisher keeps only its
    history depth (10 periods in the contract) for a subscriber that does
    not acknowledge. Returns a note for the log ("" when ``priority`` is 0).
    """
    if priority <= 0:
        return ""
    try:
        for task in Path("/proc/self/task").iterdir():
            os.sched_setscheduler(int(task.name), os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        return f" (SCHED_FIFO {priority} not applied: {err.strerror or err})"
    return f" (all threads SCHED_FIFO {priority})"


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


__all__ = [
    "HELPER_PRIORITY_BELOW",
    "apply_process_tuning",
    "fifo_all_threads",
    "fifo_priorities",
    "parse_cpus",
    "set_cpu_affinity",
]
