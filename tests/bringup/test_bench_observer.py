"""The machine-stall observer beside bench.loop, run as the bench runs it."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path


def test_observer_counts_its_wake_ups_and_writes_the_late_ones(tmp_path: Path) -> None:
    out = tmp_path / "late.txt"
    done = subprocess.run(
        [sys.executable, "-m", "eh_bringup.bench.observer", "0.3", "--period-ms", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=30,
        check=True,
    )
    found = re.fullmatch(
        r"observer: (\d+) wake-ups, worst ([0-9.]+) ms late, (\d+) later than 10 ms\n", done.stdout
    )
    assert found, done.stdout
    wakes, worst, over_10 = int(found.group(1)), float(found.group(2)), int(found.group(3))
    # 1 ms boundaries for 0.3 s: one wake-up each, fewer only after a stall (skipped boundaries).
    assert 30 <= wakes <= 300
    assert over_10 <= wakes
    late = [line.split() for line in out.read_text(encoding="utf-8").splitlines()]
    assert all(float(ms) > 3.0 for _, ms in late)
    assert worst >= max((float(ms) for _, ms in late), default=0.0)


def test_observer_stopped_by_sigterm_prints_its_figures() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "eh_bringup.bench.observer", "60"], stdout=subprocess.PIPE, text=True
    )
    try:
        time.sleep(1.0)
        proc.terminate()
        output, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0
    found = re.fullmatch(r"observer: (\d+) wake-ups, .* later than 10 ms\n", output)
    assert found, output
    assert int(found.group(1)) < 30_000, "it must stop at the signal, not run its 60 s"
