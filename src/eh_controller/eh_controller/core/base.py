"""The interface every controller core implements (no rclpy).

A controller is stepped once per control period with the newest
measurement and reference sample and returns the servovalve input. The
node (or the offline loop) owns time and data validity; the controller
owns the law and its internal states (integrators, observer).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from eh_msgs_py.samples import Measurement, ReferenceSample

SAFE_COMMAND = 0.0
"""Servovalve input that centres the spool (no flow): the safe command."""


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """Result of one controller step.

    u: servovalve input [-], always finite and within the bound.
    ok: False when the step fell back to the safe command.
    reason: why (empty when ok).
    saturated: the unbounded law exceeded the bound this step.
    """

    u: float
    ok: bool = True
    reason: str = ""
    saturated: bool = False


class Controller(Protocol):
    """A discrete-time tracking controller run at a fixed sample time."""

    @property
    def sample_time(self) -> float:
        """Control period [s] the law was designed for."""
        ...

    def reset(self) -> None:
        """Clear integrators and observer; the next step starts afresh."""
        ...

    def step(self, measurement: Measurement, reference: ReferenceSample) -> ControlOutput:
        """Compute the input for this period from the newest data."""
        ...

    def hold(self) -> None:
        """A period without valid data: freeze integrators (the node sends the safe command)."""
        ...
