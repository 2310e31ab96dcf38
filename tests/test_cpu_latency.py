"""The CPU latency request (eh_msgs_py.executors.hold_cpu_latency): the value written and held, refusals."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from eh_msgs_py import executors


@pytest.fixture(autouse=True)
def _release() -> object:
    yield None
    while executors._CPU_LATENCY_REQUEST:  # the test's requests, not left open
        import os

        os.close(executors._CPU_LATENCY_REQUEST.pop())


def test_the_value_is_written_as_a_32_bit_integer_and_the_file_kept_open(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    assert executors.hold_cpu_latency(0, device) == "CPU latency held at 0 us"
    assert device.read_bytes() == (0).to_bytes(4, sys.byteorder, signed=True)
    assert len(executors._CPU_LATENCY_REQUEST) == 1
    first = executors._CPU_LATENCY_REQUEST[0]
    # A second request replaces the first (one open request per process).
    device.write_bytes(b"")
    assert executors.hold_cpu_latency(20, device) == "CPU latency held at 20 us"
    assert device.read_bytes() == (20).to_bytes(4, sys.byteorder, signed=True)
    # The new file was opened before the old one was closed, so its number differs.
    assert len(executors._CPU_LATENCY_REQUEST) == 1
    assert [first] != executors._CPU_LATENCY_REQUEST


def test_negative_leaves_the_system_alone(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    assert executors.hold_cpu_latency(-1, device) == ""
    assert not device.exists()
    assert executors._CPU_LATENCY_REQUEST == []


def test_a_refusal_only_warns(tmp_path: Path) -> None:
    note = executors.hold_cpu_latency(0, tmp_path / "no" / "such" / "device")
    assert note.startswith("CPU latency 0 us not permitted (")
    assert executors._CPU_LATENCY_REQUEST == []
