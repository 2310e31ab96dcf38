"""eh_msgs_py.runtime.clocks.steady_offset_ns: the stamps' offset to the steady clock, read so that a
preemption between the two clocks' readings does not bias every stamp of a run."""

from __future__ import annotations

import time

from eh_msgs_py.runtime.clocks import steady_offset_ns

STALL_NS = 5_000_000
"""The preemption the fake clock simulates on its first reading [ns]."""


def test_the_offset_is_the_system_clocks_to_the_steady_one() -> None:
    naive = time.time_ns() - time.monotonic_ns()
    assert abs(steady_offset_ns() - naive) < 1_000_000


def test_a_thread_preempted_between_the_readings_does_not_bias_the_offset() -> None:
    calls = 0

    def stalled_first() -> int:
        nonlocal calls
        calls += 1
        now = time.time_ns()
        if calls == 1:
            time.sleep(STALL_NS * 1e-9)  # the thread preempted after it read this clock
        return now

    # Read one after the other, the stall lands between the readings: the offset STALL_NS too small.
    biased = stalled_first() - time.monotonic_ns()
    true = time.time_ns() - time.monotonic_ns()
    assert true - biased > STALL_NS, (true, biased)
    # Bracketed and the tightest of five, the stall is left out.
    calls = 0
    offset = steady_offset_ns(stalled_first)
    assert calls == 5
    assert abs(offset - (time.time_ns() - time.monotonic_ns())) < STALL_NS // 10
