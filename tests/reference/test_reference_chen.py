"""The Chen attractor of eq. (10): accuracy, statistics of NOTES.md, determinism, time rules."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from eh_reference.core import ChenReference, ReferenceConfig, make_reference
from eh_reference.core.measure import attractor_statistics, step_halving_error


def test_rk4_step_halving_error_is_small_and_fourth_order() -> None:
    config = ReferenceConfig()
    errors = [
        step_halving_error(dataclasses.replace(config, chen_step=step), horizon=1.0)[0]
        for step in (4e-4, 2e-4)
    ]
    # Over 1 s (before the attractor's divergence dominates) the position
    # changes by far less than a nanometre, and halving the step shrinks the
    # change by about 2^4.
    assert errors[1] < 1e-10
    assert 8.0 < errors[0] / errors[1] < 32.0


def test_default_step_changes_position_by_less_than_a_picometre_over_one_second() -> None:
    change_r, change_d4 = step_halving_error(ReferenceConfig(), horizon=1.0)
    assert change_r < 1e-12
    assert change_d4 < 1e-5


def test_statistics_match_the_notes() -> None:
    # NOTES.md: r within +-43 mm, RMS 17 mm, peaks r' 0.88 m/s, r'' 23 m/s^2,
    # r''' 680 m/s^3, r'''' 3.7e4 m/s^4, 99 % of the power below 4.6 Hz.
    # Peaks on the attractor grow with the record length; the NOTES figures
    # are typical of 5 s records, so the median over 5 s windows is compared.
    stats = attractor_statistics(ReferenceConfig(), duration=300.0, window=5.0)
    assert stats.rms == pytest.approx(0.017, rel=0.1)
    for measured, noted in zip(stats.window_peaks, (0.043, 0.88, 23.0, 680.0, 3.7e4), strict=True):
        assert measured == pytest.approx(noted, rel=0.2)
    assert stats.power_99_frequency == pytest.approx(4.6, rel=0.2)
    # No excursion beyond the stroke the scaling was chosen for.
    assert stats.record_peaks[0] < 0.06


def test_warm_up_puts_the_start_on_the_attractor() -> None:
    # Two different seeds, after the warm-up, give states in the attractor's
    # bounded region (|r|, |y| < 30, 0 < z < 50 in unscaled units).
    for seed in ((-10.0, 0.0, 37.0), (0.1, 0.2, 0.3)):
        r, y, z = ChenReference(ReferenceConfig(chen_seed=seed)).initial_state
        assert abs(r) < 30.0
        assert abs(y) < 30.0
        assert 0.0 < z < 50.0


def test_same_config_same_samples() -> None:
    config = ReferenceConfig()
    times = [0.5 + 1e-3 * i for i in range(3000)]
    a = make_reference(config, 0.01, 0.5)
    b = make_reference(config, 0.01, 0.5)
    assert [a.sample(t) for t in times] == [b.sample(t) for t in times]


def test_sample_order_does_not_change_the_values() -> None:
    config = ReferenceConfig(blend_time=0.0)
    times = [0.0013 * i + 0.25 * math.sin(i) ** 2 for i in range(2500)]
    sequential = make_reference(config)
    expected = {t: sequential.sample(t) for t in sorted(times)}
    shuffled = list(times)
    random.Random(4).shuffle(shuffled)
    jumping = make_reference(config)
    for t in shuffled:
        assert jumping.sample(t) == expected[t]


def test_samples_before_the_start_or_not_finite_are_rejected() -> None:
    reference = make_reference(ReferenceConfig(), start_time=2.0)
    with pytest.raises(ValueError, match="before the start time"):
        reference.sample(1.999)
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite"):
            reference.sample(bad)


def test_start_time_shifts_the_reference() -> None:
    config = ReferenceConfig(blend_time=0.0)
    early = make_reference(config, start_time=0.0)
    late = make_reference(config, start_time=7.25)
    for tau in (0.0, 0.3, 1.7):
        a, b = early.sample(tau), late.sample(7.25 + tau)
        assert b.stamp == 7.25 + tau
        assert (b.r, b.r_d1, b.r_d4) == pytest.approx((a.r, a.r_d1, a.r_d4), rel=1e-9, abs=1e-12)
