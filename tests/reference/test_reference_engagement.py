"""The engagement starts at the actuator's position at rest and joins the profile C4-smoothly."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from eh_msgs_py.samples import ReferenceSample
from eh_reference.core import KINDS, EngagedReference, ReferenceConfig, make_inner_reference, make_reference


def values(sample: ReferenceSample) -> np.ndarray:
    return np.array([sample.r, sample.r_d1, sample.r_d2, sample.r_d3, sample.r_d4])


@pytest.mark.parametrize("kind", KINDS)
def test_engagement_starts_at_rest_at_the_start_position(kind: str) -> None:
    reference = make_reference(ReferenceConfig(kind=kind), start_position=-0.012, start_time=3.0)
    first = reference.sample(3.0)
    assert first.stamp == 3.0
    assert tuple(values(first)) == (-0.012, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("kind", KINDS)
def test_engagement_is_c4_continuous_at_both_ends(kind: str) -> None:
    # Continuity of r..r'''' at a seam: the gap between the two sides, eps
    # before and after, shrinks at least in proportion to eps; a jump in any
    # of them would leave a gap that does not shrink.
    config = ReferenceConfig(kind=kind, blend_time=0.5)
    start_time, start_position = 2.0, 0.02
    reference = make_reference(config, start_position, start_time)
    inner = make_inner_reference(config, start_time)
    end = start_time + config.blend_time
    rest = np.array([start_position, 0.0, 0.0, 0.0, 0.0])
    start_gaps = []
    end_gaps = []
    for eps in (1e-5, 1e-6, 1e-7):
        start_gaps.append(np.abs(values(reference.sample(start_time + eps)) - rest))
        end_gaps.append(np.abs(values(reference.sample(end - eps)) - values(inner.sample(end + eps))))
    # Rounding floor: a few ulps of each signal's size over the blend.
    size = np.abs([values(reference.sample(t)) for t in np.linspace(start_time, end, 101)]).max(axis=0)
    floor = 1e-14 * size
    for gaps in (start_gaps, end_gaps):
        for wider, narrower in itertools.pairwise(gaps):
            assert np.all(narrower <= wider / 5.0 + floor), gaps
    assert tuple(values(reference.sample(end))) == tuple(values(inner.sample(end)))


def test_engagement_equals_the_inner_reference_after_the_blend() -> None:
    config = ReferenceConfig(blend_time=0.25)
    reference = make_reference(config, 0.03, 1.0)
    inner = make_inner_reference(config, 1.0)
    for t in (1.25, 1.3, 4.0):
        assert reference.sample(t) == inner.sample(t)


def test_zero_blend_time_gives_the_bare_profile() -> None:
    config = ReferenceConfig(kind="sine", blend_time=0.0)
    reference = make_reference(config, start_position=0.04, start_time=0.0)
    assert not isinstance(reference, EngagedReference)
    assert reference.sample(0.0).r_d1 == pytest.approx(2 * np.pi * config.frequency * config.amplitude)


def test_blend_stays_between_start_and_profile_for_hold() -> None:
    config = ReferenceConfig(kind="hold", offset=0.01, blend_time=1.0)
    reference = make_reference(config, start_position=-0.01, start_time=0.0)
    positions = [reference.sample(t).r for t in np.linspace(0.0, 1.0, 501)]
    assert positions[0] == -0.01
    assert positions[-1] == pytest.approx(0.01, abs=1e-15)
    assert np.all(np.diff(positions) >= 0.0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_start_is_rejected(bad: float) -> None:
    with pytest.raises(ValueError, match="start_position"):
        make_reference(ReferenceConfig(), start_position=bad)
    with pytest.raises(ValueError, match="start_time"):
        make_reference(ReferenceConfig(), start_time=bad)
