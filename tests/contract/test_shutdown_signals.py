"""The nodes' stop-signal handler (eh_msgs_py.signals.install_shutdown_signals), in a real process.

A stop signal that arrives while the handler for the previous one is inside ``SHUTDOWN.set()``
(holding the event's lock) must not deadlock the process: a killed ``eh-bringup`` sends its
children one SIGTERM per thread it loses (PR_SET_PDEATHSIG), and a container left running
forever was the result (tests/system/test_ros_container.py::test_nodes_of_a_killed_bringup_stop_cleanly).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

CHILD = textwrap.dedent(
    """
    import os, signal, threading
    from eh_msgs_py.runtime import signals

    class Nesting(threading.Event):
        # Event.set with a second SIGTERM delivered while the event's lock is held.
        def set(self):
            with self._cond:
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(10000):  # bytecodes on which Python runs the pending handler
                    pass
                self._flag = True
                self._cond.notify_all()

    signals.SHUTDOWN = Nesting()
    signals.install_shutdown_signals()
    os.kill(os.getpid(), signal.SIGTERM)
    print("stopped" if signals.SHUTDOWN.wait(5.0) else "not stopped", flush=True)
    """
)


def test_a_stop_signal_during_the_handler_does_not_deadlock() -> None:
    done = subprocess.run(
        [sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=30, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "stopped"
