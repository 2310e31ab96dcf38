"""The CPUs' wake-up latency: the PM QoS request (``/dev/cpu_dma_latency``), held while a process lives."""

from __future__ import annotations

import os
import sys
from pathlib import Path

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


__all__ = ["CPU_LATENCY_DEVICE", "hold_cpu_latency"]
