"""tools/stall_observer.c, the C observer of the machine's stalls (docs/performance.md): it builds, it
counts a wake-up per millisecond, it prints its figures, and a wrong command line is refused."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[2] / "tools" / "stall_observer.c"


@pytest.fixture(scope="module")
def observer(tmp_path_factory: pytest.TempPathFactory) -> Path:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    binary = tmp_path_factory.mktemp("observer") / "stall_observer"
    subprocess.run([compiler, "-O2", "-Wall", "-Werror", "-o", str(binary), str(SOURCE)], check=True)
    return binary


def test_counts_a_wake_up_per_millisecond(observer: Path) -> None:
    run = subprocess.run([str(observer), "1.5"], check=False, capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stderr
    found = re.search(r"(\d+) wake-ups, worst ([0-9.]+) ms late, (\d+) later than 5 ms", run.stderr)
    assert found is not None, run.stderr
    wakes, worst, over5 = int(found.group(1)), float(found.group(2)), int(found.group(3))
    # 1.5 s of 1 ms boundaries; a stall is one late wake-up, so a stalled run has fewer, never more.
    assert 1000 <= wakes <= 1500
    assert worst >= 0.0
    assert over5 <= wakes
    histogram = [int(n) for n in re.findall(r"ms late: (\d+)", run.stderr)]
    assert len(histogram) == 12
    assert sum(histogram) == wakes


def test_refuses_a_missing_duration(observer: Path) -> None:
    run = subprocess.run([str(observer)], check=False, capture_output=True, text=True, timeout=10)
    assert run.returncode == 2
    assert "usage:" in run.stderr
