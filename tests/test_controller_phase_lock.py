"""The controller's sensor phase lock (eh_controller.node.phase_correction_ns) on a simulated stream."""

from __future__ import annotations

import numpy as np
import pytest

from eh_controller.node import PHASE_MAX_SHIFT_NS, phase_correction_ns

PERIOD_NS = 1_000_000


def test_error_wraps_to_the_nearer_arrival() -> None:
    # 0.9 ms after an arrival is 0.1 ms before the next one: with a 0.2 ms target the tick moves
    # later (towards 0.2 ms after the next arrival), not 0.7 ms earlier.
    assert phase_correction_ns(0.9e-3, 0.2e-3, PERIOD_NS) > 0
    assert phase_correction_ns(0.5e-3, 0.2e-3, PERIOD_NS) < 0
    assert phase_correction_ns(0.2e-3, 0.2e-3, PERIOD_NS) == 0
    # Large errors are capped.
    assert abs(phase_correction_ns(0.65e-3, 0.2e-3, PERIOD_NS)) == PHASE_MAX_SHIFT_NS


@pytest.mark.parametrize("start_phase_us", [0, 150, 499, 501, 870])
@pytest.mark.parametrize("target_us", [50, 200, 500])
def test_lock_converges_from_any_phase_and_keeps_the_period(start_phase_us: int, target_us: int) -> None:
    rng = np.random.default_rng(start_phase_us + target_us)
    arrival_phase_ns = 330_000  # the stream's samples arrive 0.33 ms into each of its periods
    deadline = start_phase_us * 1000 + 10 * PERIOD_NS
    ticks = []
    for _ in range(400):
        jitter = int(rng.normal(0.0, 20_000))  # arrival jitter, 20 us
        latest = (deadline - arrival_phase_ns - jitter) // PERIOD_NS * PERIOD_NS + arrival_phase_ns + jitter
        age = (deadline - latest) * 1e-9
        ticks.append(deadline)
        deadline += PERIOD_NS + phase_correction_ns(age, target_us * 1e-6, PERIOD_NS)
    periods = np.diff(ticks)
    assert np.max(np.abs(periods - PERIOD_NS)) <= PHASE_MAX_SHIFT_NS
    settled = (np.asarray(ticks[-100:]) - arrival_phase_ns) % PERIOD_NS
    assert np.all(np.abs(settled - target_us * 1000) < 30_000), settled
