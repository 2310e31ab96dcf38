"""The interface every reference generator implements (no rclpy)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from eh_msgs_py.samples import ReferenceSample


@runtime_checkable
class ReferenceGenerator(Protocol):
    """A reference r(t) [m] with its exact derivatives r_d1..r_d4 [m/s^k].

    ``sample(t)`` is defined for ``t >= start_time`` [s] and raises
    ValueError before it or for a non-finite ``t``. Calls are normally made
    with nondecreasing ``t`` (every control period); any order is accepted
    and gives the same values (deterministic).
    """

    start_time: float

    def sample(self, t: float) -> ReferenceSample:
        """The reference and its derivatives at time ``t`` [s] (``stamp = t``)."""
        ...


__all__ = ["ReferenceGenerator"]
