"""Stop signals during a run: each raises :class:`~eh_bringup.errors.Interrupted` where the run is, so that
its stop path runs; while it stops they are held.

SIGINT (Ctrl-C), SIGTERM (systemd, docker, kill) and SIGHUP (a dropped terminal) each stop a run the
same way (:data:`eh_msgs_py.runtime.signals.STOP_SIGNALS`).
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from eh_bringup.bringup.errors import Interrupted
from eh_msgs_py.runtime.signals import STOP_SIGNALS

_RECEIVED: list[int] = []
"""The stop signals received since :func:`raise_on_stop_signals` (the last one names the exit status)."""


def _stop_on_signal(signum: int, _frame: object) -> None:
    # Further stop signals wait until the processes are stopped (run_stack's finally defers them).
    _RECEIVED.append(signum)
    raise Interrupted(signum)


def raise_on_stop_signals() -> dict[int, Any]:
    """From now on each stop signal raises Interrupted; the previous handlers, to restore."""
    _RECEIVED.clear()
    return {sig: signal.signal(sig, _stop_on_signal) for sig in STOP_SIGNALS}


def hold_stop_signals() -> dict[int, Any]:
    """Ignore the stop signals (main thread only); the previous handlers, to restore."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}


def restore_handlers(handlers: dict[int, Any]) -> None:
    """Put back the handlers :func:`raise_on_stop_signals` or :func:`hold_stop_signals` replaced."""
    for sig, handler in handlers.items():
        signal.signal(sig, handler)


def stop_signal_of(err: BaseException) -> int | None:
    """The stop signal that ended a run with ``err``; None when ``err`` is no stop signal.

    Interrupted names its signal; a bare KeyboardInterrupt is the last signal received (SIGINT if none).
    A RuntimeError is a stop signal only when one was received: rclpy's C++ layer turns an Interrupted
    raised inside a take into pybind11's "Unable to convert call argument".
    """
    if isinstance(err, Interrupted):
        return err.signum
    if isinstance(err, KeyboardInterrupt):
        return (_RECEIVED or [signal.SIGINT])[-1]
    if isinstance(err, RuntimeError) and _RECEIVED:
        return _RECEIVED[-1]
    return None
