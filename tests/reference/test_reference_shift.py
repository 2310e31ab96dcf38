"""ReferenceSample.at: the reference moved to another instant by its Taylor series (real-time alignment)."""

from __future__ import annotations

import numpy as np
import pytest

from eh_msgs_py.samples import ReferenceSample
from eh_reference.core import ReferenceConfig, make_reference

COEFFICIENTS = (0.004, -0.3, 25.0, -900.0, 4.0e4)
"""r(t) = sum c_k t^k / k!: a quartic, so its derivatives at t0 determine it everywhere."""


def quartic(t: float) -> ReferenceSample:
    c = COEFFICIENTS
    values = [sum(c[j] * t ** (j - k) / np.prod(range(1, j - k + 1)) for j in range(k, 5)) for k in range(5)]
    return ReferenceSample(t, *values)


@pytest.mark.parametrize("shift", [-2.5e-3, -1e-3, 3e-4, 1e-3, 4e-3])
def test_shift_is_exact_for_a_quartic(shift: float) -> None:
    start = 0.0123
    moved = quartic(start).at(start + shift)
    exact = quartic(start + shift)
    assert moved.stamp == exact.stamp
    got = np.array([moved.r, moved.r_d1, moved.r_d2, moved.r_d3, moved.r_d4])
    want = np.array([exact.r, exact.r_d1, exact.r_d2, exact.r_d3, exact.r_d4])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_zero_shift_returns_the_sample() -> None:
    sample = quartic(0.5)
    assert sample.at(0.5) is sample


@pytest.mark.parametrize("shift", [-2e-3, -1e-3, 1e-3])
def test_chen_reference_shifted_by_milliseconds_matches_its_own_sample(shift: float) -> None:
    # The fifth-derivative term bounds the error; over the Chen record it stays far below a
    # micrometre for millisecond shifts, while a shift left uncorrected is r' * shift (up to ~1 mm).
    reference = make_reference(ReferenceConfig(), start_position=0.0)
    times = np.linspace(2.0, 8.0, 61)
    position_errors, uncorrected = [], []
    for t in times:
        here = reference.sample(float(t))
        there = reference.sample(float(t) + shift)
        moved = here.at(float(t) + shift)
        position_errors.append(abs(moved.r - there.r))
        uncorrected.append(abs(here.r - there.r))
        assert moved.r_d1 == pytest.approx(there.r_d1, abs=1e-5)
    assert max(position_errors) < 1e-8
    assert max(uncorrected) > 100 * max(position_errors)
