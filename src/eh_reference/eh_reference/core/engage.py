"""Smooth engagement: blend from the actuator's position at start into a reference.

With ``x0`` the start position [m], ``T`` the blend time [s],
``tau = t - start_time`` and ``s(tau) = S(tau / T)`` the degree-9
smoothstep (see :mod:`.smooth`), the engaged reference is

    r_eng = x0 + s (r_in - x0)

and its n-th derivative, by the Leibniz rule,

    r_eng^(n) = s (r_in^(n)) + sum_{k=1..n} C(n, k) s^(k) e^(n-k),
    e = r_in - x0,  e^(j) = r_in^(j) for j >= 1.

Since s^(k) vanishes at both ends for k = 1..4, r_eng and its first four
derivatives are continuous: at ``tau = 0`` they equal (x0, 0, 0, 0, 0)
(the actuator is taken to be at rest), from ``tau = T`` on they equal the
inner reference's.
"""

from __future__ import annotations

from eh_msgs_py.samples import ReferenceSample

from .base import ReferenceGenerator
from .smooth import smoothstep9
from .timebase import check_time


class EngagedReference:
    """``inner`` blended in from ``start_position`` [m] over ``blend_time`` [s] after ``start_time``."""

    def __init__(
        self, inner: ReferenceGenerator, start_position: float, blend_time: float, start_time: float
    ) -> None:
        if not blend_time > 0.0:
            raise ValueError(f"blend_time must be > 0 s, got {blend_time!r}")
        self.start_time = start_time
        self.inner = inner
        self._x0 = start_position
        self._blend_time = blend_time
        self._end = start_time + blend_time

    def sample(self, t: float) -> ReferenceSample:
        """Engaged reference at time ``t`` [s] (``t >= start_time``)."""
        if t >= self._end:
            return self.inner.sample(t)
        tau = check_time(t, self.start_time)
        inner = self.inner.sample(t)
        inv = 1.0 / self._blend_time
        s0, s1, s2, s3, s4 = smoothstep9(tau * inv)
        s1 *= inv
        s2 *= inv * inv
        s3 *= inv * inv * inv
        s4 *= inv * inv * inv * inv
        e0 = inner.r - self._x0
        e1, e2, e3, e4 = inner.r_d1, inner.r_d2, inner.r_d3, inner.r_d4
        return ReferenceSample(
            t,
            self._x0 + s0 * e0,
            s0 * e1 + s1 * e0,
            s0 * e2 + 2.0 * s1 * e1 + s2 * e0,
            s0 * e3 + 3.0 * s1 * e2 + 3.0 * s2 * e1 + s3 * e0,
            s0 * e4 + 4.0 * s1 * e3 + 6.0 * s2 * e2 + 4.0 * s3 * e1 + s4 * e0,
        )


__all__ = ["EngagedReference"]
