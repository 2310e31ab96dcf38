"""Plain dataclasses exchanged between the cores and the ROS conversions.

These are what crosses a package boundary: the reference with its
derivatives, the measurements the controller reads, and the command it
writes. SI units throughout; ``stamp`` is the time the value refers to, in
seconds of the clock of the run (sim time in lockstep mode, steady clock in
real-time mode). Pure Python, no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Reference piston position and its exact time derivatives.

    r [m], r_d1 [m/s], r_d2 [m/s^2], r_d3 [m/s^3], r_d4 [m/s^4] at ``stamp`` [s].
    """

    stamp: float
    r: float
    r_d1: float
    r_d2: float
    r_d3: float
    r_d4: float

    def at(self, stamp: float) -> ReferenceSample:
        """The reference at ``stamp`` [s]: the Taylor series of r from its four derivatives.

        Exact for a quartic; for the Chen reference the fifth-derivative term
        leaves at most 3e-11 m for a 1 ms shift and 8e-10 m for 2 ms (28 s of
        the record, tests/reference/test_reference_shift.py). A real-time controller
        uses it to evaluate r at the instant its measurement was taken, since
        the reference and sensor streams tick independently.
        """
        h = stamp - self.stamp
        if h == 0.0:
            return self
        d4 = self.r_d4
        d3 = self.r_d3 + h * d4
        d2 = self.r_d2 + h * (self.r_d3 + h * d4 / 2.0)
        d1 = self.r_d1 + h * (self.r_d2 + h * (self.r_d3 / 2.0 + h * d4 / 6.0))
        r = self.r + h * (self.r_d1 + h * (self.r_d2 / 2.0 + h * (self.r_d3 / 6.0 + h * d4 / 24.0)))
        return ReferenceSample(stamp, r, d1, d2, d3, d4)


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the controller measures of the actuator at ``stamp`` [s].

    piston_position x1 [m], piston_velocity x2 [m/s], load_pressure x3 [Pa],
    spool_position x4 [m]. The spool velocity x5 of the simulation plant is
    not measured (the paper's design model has no x5).
    """

    stamp: float
    piston_position: float
    piston_velocity: float
    load_pressure: float
    spool_position: float


@dataclass(frozen=True, slots=True)
class Command:
    """Servovalve input u [-, normalised valve command, the paper's u] at ``stamp`` [s]."""

    stamp: float
    u: float
