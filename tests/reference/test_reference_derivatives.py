"""Every derivative of every reference equals the finite difference of the next-lower one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from eh_msgs_py.samples import ReferenceSample
from eh_reference.core import KINDS, ReferenceConfig, make_reference, smoothstep9

START_TIME = 1.0
START_POSITION = 0.005


def values(sample: ReferenceSample) -> tuple[float, float, float, float, float]:
    return sample.r, sample.r_d1, sample.r_d2, sample.r_d3, sample.r_d4


def check_times(config: ReferenceConfig) -> list[float]:
    """Times spread over the blend, the step's rise and beyond, off and on the internal grid.

    None within delta of a seam (blend end, rise start and end): the profiles
    are C4 there, not C5, which the engagement tests cover.
    """
    tau = list(np.linspace(0.013, 3.0, 41))
    tau += [0.4 * config.blend_time]
    tau += list(config.step_time + config.step_rise_time * np.array([0.1, 0.37, 0.5, 0.83]))
    return [START_TIME + t for t in tau]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("delta", [1e-5, 3e-5, 1e-4])
def test_derivatives_match_central_differences(kind: str, delta: float) -> None:
    # A central difference over +-delta errs by delta^2/6 times the third
    # derivative of the differenced signal; combining the differences over
    # delta and 2 delta (Richardson) cancels that term, leaving an error of
    # order delta^4 (below 1e-8 of each derivative's peak here) so that the
    # tolerance can be tight for every profile, including the 50 ms step.
    config = ReferenceConfig(kind=kind)
    reference = make_reference(config, START_POSITION, START_TIME)
    times = check_times(config)
    exact = np.array([values(reference.sample(t)) for t in times])

    def central(d: float) -> np.ndarray:
        lower = np.array([values(reference.sample(t - d)) for t in times])
        upper = np.array([values(reference.sample(t + d)) for t in times])
        difference: np.ndarray = (upper - lower)[:, :4] / (2.0 * d)
        return difference

    differences = (4.0 * central(delta) - central(2.0 * delta)) / 3.0
    scale = np.maximum(np.abs(exact[:, 1:]).max(axis=0), 1e-9)
    error = np.abs(differences - exact[:, 1:]).max(axis=0) / scale
    assert np.all(error < 1e-7), f"{kind}: relative errors of r_d1..r_d4 {error}"


def test_chen_derivatives_match_across_internal_grid_points() -> None:
    # Differences that straddle an internal RK4 grid point, centred on grid
    # points themselves and just off them (Richardson, as above).
    config = ReferenceConfig(blend_time=0.0)
    reference = make_reference(config)
    peaks = np.array([0.88, 23.0, 680.0, 3.7e4])  # NOTES.md, m/s^k
    delta = 1e-5
    for k in (12345, 20000, 31416):
        for t in (k * config.chen_step, k * config.chen_step + 0.3 * delta):
            exact = values(reference.sample(t))
            central = [
                (np.array(values(reference.sample(t + d))) - np.array(values(reference.sample(t - d))))[:4]
                / (2 * d)
                for d in (delta, 2 * delta)
            ]
            differences = (4.0 * central[0] - central[1]) / 3.0
            assert np.all(np.abs(differences - np.array(exact[1:])) < 1e-8 * peaks), (k, t)


def test_smoothstep_derivatives_and_ends() -> None:
    assert smoothstep9(0.0) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert smoothstep9(1.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    # Near either end S^(k) vanishes like 126 * 5!/(5 - k)! * eps^(5 - k) (S = 126 u^5 + ...).
    eps = 1e-4
    for order in range(1, 5):
        bound = 1.01 * 126 * math.factorial(5) / math.factorial(5 - order) * eps ** (5 - order)
        assert abs(smoothstep9(eps)[order]) <= bound
        assert abs(smoothstep9(1.0 - eps)[order]) <= bound
    delta = 1e-6
    for u in np.linspace(0.01, 0.99, 25):
        lower, mid, upper = smoothstep9(u - delta), smoothstep9(u), smoothstep9(u + delta)
        for order in range(4):
            assert (upper[order] - lower[order]) / (2 * delta) == pytest.approx(mid[order + 1], abs=1e-6)
    grid = np.linspace(0.0, 1.0, 1001)
    assert np.all(np.diff([smoothstep9(u)[0] for u in grid]) >= 0.0)


def test_sine_is_the_closed_form() -> None:
    config = ReferenceConfig(
        kind="sine", blend_time=0.0, amplitude=0.02, frequency=2.0, phase=0.3, offset=0.01
    )
    reference = make_reference(config, start_time=0.5)
    tau = 0.123
    omega = 2 * np.pi * 2.0
    sample = reference.sample(0.5 + tau)
    angle = omega * tau + 0.3
    assert sample.r == pytest.approx(0.01 + 0.02 * np.sin(angle), rel=1e-14)
    assert sample.r_d4 == pytest.approx(0.02 * omega**4 * np.sin(angle), rel=1e-12)


def test_step_settles_at_offset_plus_size() -> None:
    config = ReferenceConfig(kind="step", blend_time=0.0, offset=0.002, step_size=-0.01)
    reference = make_reference(config)
    before = reference.sample(config.step_time)
    after = reference.sample(config.step_time + config.step_rise_time)
    assert values(before) == (0.002, 0.0, 0.0, 0.0, 0.0)
    assert values(after) == pytest.approx((0.002 - 0.01, 0.0, 0.0, 0.0, 0.0), abs=1e-15)


def test_offset_shifts_only_the_position() -> None:
    base = ReferenceConfig(blend_time=0.0)
    shifted = dataclasses.replace(base, offset=0.01)
    a = make_reference(base).sample(2.5)
    b = make_reference(shifted).sample(2.5)
    assert b.r == pytest.approx(a.r + 0.01, abs=1e-15)
    assert values(b)[1:] == values(a)[1:]
