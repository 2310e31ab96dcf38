"""Stop signals: SIGINT, SIGTERM and SIGHUP set :data:`SHUTDOWN`; a child stops when its supervisor dies."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Each stops a process the way Ctrl-C does: SIGTERM (systemd, docker, kill, ``ros2 launch``), SIGHUP (a
dropped terminal)."""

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
    ``eh-bringup`` was SIGKILLed, 2 of 8 kills under a CPU hog; tests/system/test_ros_container.py).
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
    for sig in STOP_SIGNALS:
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


__all__ = ["PARENT_PID_ENV", "SHUTDOWN", "STOP_SIGNALS", "install_shutdown_signals", "stop_with_parent"]
