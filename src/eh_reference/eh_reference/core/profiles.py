"""Closed-form test profiles with exact derivatives: hold, smoothed step, sine, multisine.

Each profile is a function of ``tau = t - start_time`` [s] and returns a
:class:`~eh_msgs_py.samples.ReferenceSample` with r [m] and r_d1..r_d4
[m/s^k] computed analytically, the same outputs as the Chen reference, so
that the controller can be tuned on simple signals.
"""

from __future__ import annotations

import math

import numpy as np

from eh_msgs_py.samples import ReferenceSample

from .smooth import smoothstep9
from .timebase import check_time


class HoldProfile:
    """Constant position ``offset`` [m]; all derivatives zero."""

    def __init__(self, offset: float, start_time: float = 0.0) -> None:
        self.start_time = start_time
        self._offset = offset

    def sample(self, t: float) -> ReferenceSample:
        """Reference at time ``t`` [s] (``t >= start_time``)."""
        check_time(t, self.start_time)
        return ReferenceSample(t, self._offset, 0.0, 0.0, 0.0, 0.0)


class StepProfile:
    """``offset + size * S((tau - step_time) / rise_time)`` with S the degree-9 smoothstep.

    A step of ``size`` [m] that starts rising at ``tau = step_time`` [s] and
    settles ``rise_time`` [s] later, continuous up to the fourth derivative.
    """

    def __init__(
        self, offset: float, size: float, step_time: float, rise_time: float, start_time: float = 0.0
    ) -> None:
        if not rise_time > 0.0:
            raise ValueError(f"rise_time must be > 0 s, got {rise_time!r}")
        self.start_time = start_time
        self._offset = offset
        self._size = size
        self._step_time = step_time
        self._rise_time = rise_time

    def sample(self, t: float) -> ReferenceSample:
        """Reference at time ``t`` [s] (``t >= start_time``)."""
        tau = check_time(t, self.start_time)
        s0, s1, s2, s3, s4 = smoothstep9((tau - self._step_time) / self._rise_time)
        size = self._size
        inv = 1.0 / self._rise_time
        return ReferenceSample(
            t,
            self._offset + size * s0,
            size * s1 * inv,
            size * s2 * inv * inv,
            size * s3 * inv * inv * inv,
            size * s4 * inv * inv * inv * inv,
        )


class MultisineProfile:
    """``offset + sum_i A_i sin(2 pi f_i tau + phi_i)``; a sine is the one-component case.

    amplitudes A_i [m], frequencies f_i [Hz], phases phi_i [rad].
    """

    def __init__(
        self,
        offset: float,
        amplitudes: tuple[float, ...],
        frequencies: tuple[float, ...],
        phases: tuple[float, ...],
        start_time: float = 0.0,
    ) -> None:
        if not len(amplitudes) == len(frequencies) == len(phases):
            raise ValueError("amplitudes, frequencies and phases must have the same length")
        self.start_time = start_time
        self._offset = offset
        self._components = tuple(
            (amp, 2.0 * math.pi * freq, ph)
            for amp, freq, ph in zip(amplitudes, frequencies, phases, strict=True)
        )

    def sample(self, t: float) -> ReferenceSample:
        """Reference at time ``t`` [s] (``t >= start_time``)."""
        tau = check_time(t, self.start_time)
        r = self._offset
        d1 = d2 = d3 = d4 = 0.0
        for amp, omega, ph in self._components:
            angle = omega * tau + ph
            s = amp * math.sin(angle)
            c = amp * math.cos(angle)
            w2 = omega * omega
            r += s
            d1 += omega * c
            d2 -= w2 * s
            d3 -= w2 * omega * c
            d4 += w2 * w2 * s
        return ReferenceSample(t, r, d1, d2, d3, d4)


def excitation_components(
    amplitude: float,
    max_velocity: float,
    max_acceleration: float,
    min_frequency: float,
    max_frequency: float,
    components: int,
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(amplitudes [m], frequencies [Hz], phases [rad]) of a safe identification multisine.

    Frequencies: harmonics of ``min_frequency``, log-spaced up to ``max_frequency`` (rounded to
    distinct harmonics, so the signal is periodic with period 1 / min_frequency). Amplitudes fall
    as 1/sqrt(f), between equal position (the spring dominates) and equal velocity per line
    (measured with eh-bag identify and the 'rig' sensors: 1/f reached 0.15 m/s and left the
    Coulomb friction and bd unresolved, 1/sqrt(f) reaches 0.25 m/s and resolves them to 6 % and
    18 %); phases after Schroeder (low crest factor).
    The whole is scaled so that over one period |r| <= ``amplitude``, |r'| <= ``max_velocity``
    and |r''| <= ``max_acceleration`` (checked on a grid of 64 points per period of the highest
    line): the stroke, the valve flow and the force the run may ask for.
    """
    top = max(1, round(max_frequency / min_frequency))
    harmonics = np.unique(np.round(np.geomspace(1, top, components)).astype(int))
    frequencies = harmonics * min_frequency
    count = frequencies.size
    phases = -math.pi * np.arange(count) * (np.arange(count) + 1) / count
    shape = 1.0 / np.sqrt(frequencies)
    period = 1.0 / min_frequency
    grid = np.arange(0.0, period, 1.0 / (64.0 * frequencies[-1]))
    omega = 2.0 * math.pi * frequencies
    angles = np.outer(grid, omega) + phases
    position = np.abs(np.sin(angles) @ shape).max()
    velocity = np.abs(np.cos(angles) @ (shape * omega)).max()
    acceleration = np.abs(np.sin(angles) @ (shape * omega**2)).max()
    scale = min(amplitude / position, max_velocity / velocity, max_acceleration / acceleration)
    return (
        tuple(float(a) for a in scale * shape),
        tuple(float(f) for f in frequencies),
        tuple(float(p) for p in phases),
    )


__all__ = ["HoldProfile", "MultisineProfile", "StepProfile", "excitation_components"]
