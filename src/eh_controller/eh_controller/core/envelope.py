"""The safety envelope of the control step: stroke and speed limits (pure, no rclpy).

The limits are the piston joint's (:class:`eh_msgs_py.robot_description.JointLimits`: the URDF's
``<limit>`` and ``<safety_controller>``). Each step that has good data (the watchdog's STEP) goes
through :meth:`Envelope.step` before the law:

- TRACKING: the reference is shaped so that it stays inside the soft limits. Within
  ``[soft_lower + band, soft_upper - band]`` it is passed on untouched (the very same sample:
  a reference that stays there gives bit-identical commands); beyond, its position is saturated
  smoothly towards the soft limit, r_s = sigma(r), and its four derivatives follow by the chain
  rule (Faa di Bruno), so that position, velocity, acceleration, jerk and snap stay one
  consistent trajectory for the law's z1..z4 (eqs. 11-31 need r..r4). sigma is
  hi - band + band g((r - hi + band) / band) with g(y) = y (1 + y^5)^(-1/5): g(0) = 0, g'(0) = 1
  and g''..g''''(0) = 0 (a C5 join to the identity), g' = (1 + y^5)^(-6/5) > 0 and g -> 1, so
  r_s never reaches the soft limit. Mirrored at the lower limit.
- LIMIT: entered when the measured position is beyond a soft limit or the measured speed beyond
  the joint's velocity limit. The law is not stepped (its integrators held); the command brakes
  towards the inside and holds, as ros2_control's safety controller bounds a joint's speed:
  v_soft = clamp(-k_position (x1 - x_hold), -velocity, velocity) [m/s], with x_hold
  ``hold_margin`` inside the soft limit crossed (or the position where the speed tripped), and
  u = v_soft / kq(x3) + k_velocity (v_soft - x2), bounded by u_max, where
  kq = gamma sqrt(Ps -/+ x3) Ka / alpha is the design model's flow gain (8) (the steady piston
  speed per unit u). After at least ``hold_time`` in LIMIT, once the piston is inside the soft
  limits, slower than the limit, and the reference is inside the soft limits again, tracking
  resumes by itself: the law is reset and the shaped reference is blended in from the piston's
  position over ``blend_time`` (degree-9 smoothstep, C4, as the reference node's engagement).

Disabled (``enabled`` false), every step passes the reference through and never enters LIMIT;
the closest approach to each limit is still measured. The counters are what /diagnostics and
``eh-bag report`` show.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

from eh_controller.core.model import DesignModel
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.params import spec, validate_fields
from eh_msgs_py.robot_description import JointLimits
from eh_msgs_py.samples import Measurement, ReferenceSample


@dataclass(frozen=True)
class EnvelopeConfig:
    """Settings of the envelope (the controller node's ``envelope.*`` parameters)."""

    enabled: bool = spec(True, description="shape the reference and brake beyond the soft limits (LIMIT)")
    band: float = spec(
        0.015,
        unit="m",
        low=0.0,
        low_inclusive=False,
        description="the reference is shaped within this distance of a soft limit (untouched further inside)",
    )
    hold_margin: float = spec(
        0.002, unit="m", low=0.0, description="LIMIT holds the piston this far inside the soft limit crossed"
    )
    hold_time: float = spec(0.2, unit="s", low=0.0, description="least time in LIMIT before tracking resumes")
    blend_time: float = spec(
        0.5,
        unit="s",
        low=0.0,
        low_inclusive=False,
        description="on resuming, the reference is blended in from the piston's position over this time",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


class EnvelopeState(enum.StrEnum):
    """As /diagnostics reports it."""

    TRACKING = "tracking"
    LIMIT = "limit"


class EnvelopeDecision(NamedTuple):
    """What the step does: track ``reference`` (reset the law first when ``reset``), or, in LIMIT
    (``reference`` None), publish ``u``. ``event``: a transition to log (empty: none). (A named tuple:
    built every period, it costs a fifth of a frozen dataclass.)"""

    reference: ReferenceSample | None
    u: float = 0.0
    reset: bool = False
    event: str = ""


_PRESSURE_FLOOR = 1e5
"""[Pa] floor under Ps -/+ x3 in the flow gain (as the law's, docs/controller.md section 4)."""


def _saturation(y: float) -> tuple[float, float, float, float, float]:
    """g(y) = y (1 + y^5)^(-1/5) and its first four derivatives, y >= 0."""
    y2 = y * y
    y4 = y2 * y2
    q = 1.0 + y4 * y
    q11 = q ** (-11.0 / 5.0)
    q16 = q11 / q
    q21 = q16 / q
    g = y * q ** (-1.0 / 5.0)
    g1 = q11 * q
    g2 = -6.0 * y4 * q11
    g3 = -24.0 * y2 * y * q11 + 66.0 * y4 * y4 * q16
    g4 = -72.0 * y2 * q11 + 792.0 * y4 * y2 * y * q16 - 1056.0 * y4 * y4 * y4 * q21
    return g, g1, g2, g3, g4


def shape_reference(reference: ReferenceSample, limits: JointLimits, band: float) -> ReferenceSample:
    """The reference saturated smoothly inside the soft limits (see the module docstring); the same
    object when it lies ``band`` or more inside them."""
    r = reference.r
    high = limits.soft_upper - band
    low = limits.soft_lower + band
    if low <= r <= high:
        return reference
    if r > high:
        g, g1, g2, g3, g4 = _saturation((r - high) / band)
        s0, s1, s2, s3, s4 = high + band * g, g1, g2 / band, g3 / band**2, g4 / band**3
    else:
        g, g1, g2, g3, g4 = _saturation((low - r) / band)
        s0, s1, s2, s3, s4 = low - band * g, g1, -g2 / band, g3 / band**2, -g4 / band**3
    d1, d2, d3, d4 = reference.r_d1, reference.r_d2, reference.r_d3, reference.r_d4
    return ReferenceSample(
        reference.stamp,
        s0,
        s1 * d1,
        s2 * d1 * d1 + s1 * d2,
        s3 * d1**3 + 3.0 * s2 * d1 * d2 + s1 * d3,
        s4 * d1**4 + 6.0 * s3 * d1 * d1 * d2 + s2 * (3.0 * d2 * d2 + 4.0 * d1 * d3) + s1 * d4,
    )


_SMOOTHSTEP9 = (0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0)
"""Coefficients (x^0 .. x^9) of the degree-9 smoothstep S: S(0) = 0, S(1) = 1, S' .. S'''' = 0 at both."""


def _smoothstep(x: float) -> tuple[float, float, float, float, float]:
    """S(x) and its first four derivatives on [0, 1]."""
    out = []
    coefficients = list(_SMOOTHSTEP9)
    for _ in range(5):
        value = 0.0
        for c in reversed(coefficients):
            value = value * x + c
        out.append(value)
        coefficients = [i * c for i, c in enumerate(coefficients)][1:]
    return out[0], out[1], out[2], out[3], out[4]


def blend_reference(reference: ReferenceSample, start: float, tau: float, duration: float) -> ReferenceSample:
    """``start`` [m] (at rest) blended into ``reference`` over ``duration`` [s], ``tau`` [s] into it
    (Leibniz rule on start + S(tau / T) (r - start))."""
    if tau >= duration:
        return reference
    inv = 1.0 / duration
    s0, s1, s2, s3, s4 = _smoothstep(max(tau, 0.0) * inv)
    s1, s2, s3, s4 = s1 * inv, s2 * inv**2, s3 * inv**3, s4 * inv**4
    e0 = reference.r - start
    e1, e2, e3, e4 = reference.r_d1, reference.r_d2, reference.r_d3, reference.r_d4
    return ReferenceSample(
        reference.stamp,
        start + s0 * e0,
        s0 * e1 + s1 * e0,
        s0 * e2 + 2.0 * s1 * e1 + s2 * e0,
        s0 * e3 + 3.0 * s1 * e2 + 3.0 * s2 * e1 + s3 * e0,
        s0 * e4 + 4.0 * s1 * e3 + 6.0 * s2 * e2 + 4.0 * s3 * e1 + s4 * e0,
    )


class Envelope:
    """The envelope's state machine; one :meth:`step` per control step with good data."""

    def __init__(
        self,
        limits: JointLimits,
        config: EnvelopeConfig | None = None,
        model: DesignModel | None = None,
        u_max: float = math.inf,
    ) -> None:
        self.limits = limits
        self.config = config if config is not None else EnvelopeConfig()
        self._model = model if model is not None else DesignModel()
        self._u_max = u_max
        self.state = EnvelopeState.TRACKING
        self.reason = ""
        self.last_reason = ""
        """Why LIMIT was entered the last time (kept after it is left: a report that comes after a short
        LIMIT still names it)."""
        self.limit_entries = 0
        self.limit_time_s = 0.0
        self.min_position = math.inf
        self.max_position = -math.inf
        self.max_speed = 0.0
        self._entered = 0.0
        self._hold = 0.0
        self._blend_start = math.nan
        self._blend_from = 0.0
        self._last: tuple[float, float] | None = None
        self._fast = (0.0, 0.0, 0.0, 0.0, 0.0)
        self.reconfigure(limits, self.config)

    def reconfigure(self, limits: JointLimits, config: EnvelopeConfig, u_max: float | None = None) -> None:
        """New limits or settings (a robot_description received, a parameter change); the state stays."""
        self.limits, self.config = limits, config
        if u_max is not None:
            self._u_max = u_max
        # The common step's bounds: piston inside the soft limits, slower than the limit, reference
        # in the untouched zone.
        band = config.band
        self._fast = (
            limits.soft_lower,
            limits.soft_upper,
            limits.velocity,
            limits.soft_lower + band,
            limits.soft_upper - band,
        )

    @property
    def shown_state(self) -> str:
        """The state as /diagnostics and view/state show it: ``tracking``, ``limit``, or ``off``."""
        return self.state.value if self.config.enabled else "off"

    def diagnostics(self, source: str) -> dict[str, object]:
        """The /diagnostics values of the envelope (keys of :mod:`eh_msgs_py.diagnostics`); ``source``:
        where the limits come from."""
        lim = self.limits
        seen = self.min_position <= self.max_position
        limit_values = (lim.lower, lim.upper, lim.soft_lower, lim.soft_upper, lim.velocity)
        return {
            diag.KEY_ENVELOPE: self.shown_state,
            diag.KEY_LIMIT_ENTRIES_TOTAL: self.limit_entries,
            diag.KEY_LIMIT_TIME_TOTAL: self.limit_time_s,
            diag.KEY_LIMITS_SOURCE: source,
            **dict(zip(diag.ENVELOPE_LIMIT_KEYS, limit_values, strict=True)),
            diag.KEY_POSITION_MIN: self.min_position if seen else math.nan,
            diag.KEY_POSITION_MAX: self.max_position if seen else math.nan,
            diag.KEY_SPEED_MAX: self.max_speed,
        }

    def _speed(self, m: Measurement) -> float:
        """The measured speed [m/s]: x2, or without a velocity sensor the position's difference."""
        if math.isfinite(m.piston_velocity):
            return m.piston_velocity
        if self._last is None or m.stamp <= self._last[0]:
            return 0.0
        return (m.piston_position - self._last[1]) / (m.stamp - self._last[0])

    def _trip(self, x1: float, speed: float) -> str:
        lim = self.limits
        if x1 > lim.soft_upper:
            self._hold = lim.soft_upper - self.config.hold_margin
            return f"position {x1 * 1e3:.2f} mm beyond the soft upper limit {lim.soft_upper * 1e3:g} mm"
        if x1 < lim.soft_lower:
            self._hold = lim.soft_lower + self.config.hold_margin
            return f"position {x1 * 1e3:.2f} mm beyond the soft lower limit {lim.soft_lower * 1e3:g} mm"
        if abs(speed) > lim.velocity:
            margin = self.config.hold_margin
            self._hold = min(max(x1, lim.soft_lower + margin), lim.soft_upper - margin)
            return f"speed {abs(speed):.3f} m/s beyond the velocity limit {lim.velocity:g} m/s"
        return ""

    def brake_command(self, m: Measurement, speed: float) -> float:
        """LIMIT: the command that drives the piston to the hold position and keeps it there."""
        lim, model = self.limits, self._model
        v_soft = min(max(-lim.k_position * (m.piston_position - self._hold), -lim.velocity), lim.velocity)
        side = 1.0 if v_soft > 0.0 else -1.0
        head = max(model.Ps - side * m.load_pressure, _PRESSURE_FLOOR)
        flow_gain = model.gamma * math.sqrt(head) * model.Ka / model.alpha
        u = v_soft / flow_gain + lim.k_velocity * (v_soft - speed)
        return min(max(u, -self._u_max), self._u_max)

    def step(self, measurement: Measurement, reference: ReferenceSample, period: float) -> EnvelopeDecision:
        """One control step with good data: what to track, or the LIMIT command. ``period`` [s]: the
        time this step stands for (counted as time in LIMIT when in it)."""
        x1 = measurement.piston_position
        speed = measurement.piston_velocity
        if math.isnan(speed):  # no velocity sensor
            speed = self._speed(measurement)
        self._last = (measurement.stamp, x1)
        self.min_position = min(self.min_position, x1)
        self.max_position = max(self.max_position, x1)
        self.max_speed = max(self.max_speed, abs(speed))
        config = self.config
        if not config.enabled:
            return EnvelopeDecision(reference)
        soft_lower, soft_upper, velocity, low, high = self._fast
        if (
            soft_lower <= x1 <= soft_upper
            and -velocity <= speed <= velocity
            and low <= reference.r <= high
            and self.state is EnvelopeState.TRACKING
            and math.isnan(self._blend_start)  # no blend in progress
        ):
            return EnvelopeDecision(reference)
        event = ""
        if self.state is EnvelopeState.TRACKING:
            reason = self._trip(x1, speed)
            if reason:
                self.state, self.reason = EnvelopeState.LIMIT, reason
                self.last_reason = reason
                self.limit_entries += 1
                self._entered = measurement.stamp
                event = f"LIMIT: {reason}: braking"
        if self.state is EnvelopeState.LIMIT:
            lim = self.limits
            back = (
                measurement.stamp - self._entered >= config.hold_time
                and lim.inside_soft(x1)
                and abs(speed) <= lim.velocity
                and lim.inside_soft(reference.r)
            )
            if not back:
                self.limit_time_s += period
                return EnvelopeDecision(None, self.brake_command(measurement, speed), event=event)
            self.state, self.reason = EnvelopeState.TRACKING, ""
            self._blend_start, self._blend_from = measurement.stamp, x1
            shaped = blend_reference(shape_reference(reference, lim, config.band), x1, 0.0, config.blend_time)
            return EnvelopeDecision(shaped, reset=True, event="tracking resumed: piston and reference inside")
        shaped = shape_reference(reference, self.limits, config.band)
        if not math.isnan(self._blend_start):
            tau = measurement.stamp - self._blend_start
            if tau >= config.blend_time:
                self._blend_start = math.nan
            else:
                shaped = blend_reference(shaped, self._blend_from, tau, config.blend_time)
        return EnvelopeDecision(shaped, event=event)


__all__ = [
    "Envelope",
    "EnvelopeConfig",
    "EnvelopeDecision",
    "EnvelopeState",
    "blend_reference",
    "shape_reference",
]
