"""Fault injection on the simulated piston position sensor (no rclpy): a frozen reading or a jump.

For tests and benchmarks of the controller's plausibility checks
(eh_controller.core.plausibility). The simulator node's ``sensor_fault.*``
parameters build one :class:`PistonSensorFault`; every published piston
position passes through :meth:`PistonSensorFault.apply` with the time
since the run's first period (period k at ``k * period``):

- ``freeze``: from ``start_s`` for ``duration_s`` the reading stays at the
  value of the first period at or after ``start_s``, bit-identical (a dead
  sensor interface repeating its last frame, with fresh stamps);
- ``jump``: from ``start_s`` for ``duration_s`` the reading is offset by
  ``jump_m`` (a step out and, at the end, one back).

``duration_s`` 0: to the end of the run. ``kind`` ``none`` (the default): no fault.
"""

from __future__ import annotations

from dataclasses import dataclass

from eh_msgs_py.params import spec, validate_fields

FAULT_KINDS = ("none", "freeze", "jump")


@dataclass(frozen=True)
class SensorFaultConfig:
    """The simulator's ``sensor_fault.*`` parameters."""

    kind: str = spec("none", description="piston position fault", choices=FAULT_KINDS)
    start_s: float = spec(1.0, unit="s", low=0.0, description="when the fault starts, after the first period")
    duration_s: float = spec(0.0, unit="s", low=0.0, description="how long it lasts (0: to the end)")
    jump_m: float = spec(0.01, unit="m", description="jump: offset added to the reading")

    def __post_init__(self) -> None:
        validate_fields(self)


class PistonSensorFault:
    """The fault of :class:`SensorFaultConfig` applied to the piston position readings."""

    def __init__(self, config: SensorFaultConfig) -> None:
        self.config = config
        self._held: float | None = None

    def active(self, t: float) -> bool:
        """Whether the fault acts at ``t`` [s] since the first period."""
        c = self.config
        if c.kind == "none" or t < c.start_s - 1e-9:
            return False
        return c.duration_s <= 0.0 or t < c.start_s + c.duration_s - 1e-9

    def apply(self, t: float, position: float) -> float:
        """The reading published at ``t`` [s] for the sensor's ``position`` [m]."""
        if not self.active(t):
            self._held = None
            return position
        if self.config.kind == "jump":
            return position + self.config.jump_m
        if self._held is None:
            self._held = position
        return self._held
