"""The CPU latency request (eh_msgs_py.runtime.latency.hold_cpu_latency): written, held, refused."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from eh_msgs_py.runtime import latency


@pytest.fixture(autouse=True)
def _release() -> object:
    yield None
    while latency._CPU_LATENCY_REQUEST:  # the test's requests, not left open
        import os

        os.close(latency._CPU_LATENCY_REQUEST.pop())


def test_the_value_is_written_as_a_32_bit_integer_and_the_file_kept_open(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    assert latency.hold_cpu_latency(0, device) == "CPU latency held at 0 us"
    assert device.read_bytes() == (0).to_bytes(4, sys.byteorder, signed=True)
    assert len(latency._CPU_LATENCY_REQUEST) == 1
    first = latency._CPU_LATENCY_REQUEST[0]
    # A second request replaces the first (one open request per process).
    device.write_bytes(b"")
    assert latency.hold_cpu_latency(20, device) == "CPU latency held at 20 us"
    assert device.read_bytes() == (20).to_bytes(4, sys.byteorder, signed=True)
    # The new file was opened before the old one was closed, so its number differs.
    assert len(latency._CPU_LATENCY_REQUEST) == 1
    assert [first] != latency._CPU_LATENCY_REQUEST


def test_negative_leaves_the_system_alone(tmp_path: Path) -> None:
    device = tmp_path / "cpu_dma_latency"
    assert latency.hold_cpu_latency(-1, device) == ""
    assert not device.exists()
    assert latency._CPU_LATENCY_REQUEST == []


def test_a_refusal_only_warns(tmp_path: Path) -> None:
    note = latency.hold_cpu_latency(0, tmp_path / "no" / "such" / "device")
    assert note.startswith("CPU latency 0 us not permitted (")
    assert latency._CPU_LATENCY_REQUEST == []
