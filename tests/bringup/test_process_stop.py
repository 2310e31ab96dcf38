"""eh_bringup.processes: a process stopped after a stop signal left Popen's waitpid lock held.

A stop signal of the run raises Interrupted wherever the main thread is (eh_bringup.bringup.signals); raised
inside ``Popen.poll`` between the lock's acquire and its ``try``, it leaves the lock held, and every later
``Popen.wait`` times out on a process long gone. The stop path reaps with ``os.waitpid`` itself.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from eh_bringup.processes import ProcessGroup


def test_stop_reaps_a_process_whose_waitpid_lock_a_signal_left_held(tmp_path: Path) -> None:
    group = ProcessGroup(dict(os.environ), tmp_path)
    proc = group.start("sleeper", [sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        assert proc.running()
        # What the Interrupted raised between acquire and try leaves behind.
        assert proc.popen._waitpid_lock.acquire(False)  # type: ignore[attr-defined]
        begin = time.monotonic()
        code = proc.stop(timeout=2.0)
        assert time.monotonic() - begin < 5.0
        assert code != 0, code  # SIGINT ended it
        assert not proc.running()
    finally:
        if proc.popen.returncode is None:
            os.killpg(proc.popen.pid, signal.SIGKILL)
