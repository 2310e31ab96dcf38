"""Plausibility of the piston position sensor, as a pure check (no rclpy).

The watchdog (:mod:`eh_controller.core.watchdog`) catches samples that are
missing, stale, non-finite or out of range; this catches a sensor that
reads plausible values that cannot be true:

- a jump: the position moved farther between two samples than the joint's
  velocity limit allows, ``|x1_k - x1_(k-1)| > max_velocity * dt +
  jump_tolerance`` with dt the difference of their stamps (a lost sample
  widens the bound with it). ``jump_tolerance`` covers the sensor's noise
  and resolution. The fault is that sample (a spike is two: out and back).
- frozen: the position bit-identical over ``frozen_time_s`` (stamp time)
  while the valve is commanded open, ``|u| >= frozen_min_command`` on
  every sample of that stretch. A real position sensor on a moving piston
  changes in its last bit; a dead one (an SSI interface repeating its last
  frame, a driver republishing a stale value with fresh stamps) does not.
  Once found, the fault stays while the reading stays bit-identical, even
  with the valve closed by the safe command, and ends with the first
  reading that differs.

A quantised sensor repeats itself bit-identically while the piston is
slow; the defaults keep a wide margin on the simulator's ``rig`` and
``poor`` presets in normal runs (docs/faults.md, "Plausibility"). Either
check is off at 0 (``max_velocity`` 0, ``frozen_time_s`` 0).

The node feeds :meth:`Plausibility.observe` every accepted piston sample
with the last command sent, and hands a non-empty reason to the watchdog
as an invalid ``joint_states`` (the safe command, counted as a fault,
named on /diagnostics).
"""

from __future__ import annotations

from dataclasses import dataclass

from eh_msgs_py.params import spec, validate_fields

PAPER_MAX_VELOCITY = 5.0
"""Default velocity limit of the piston [m/s]: the paper's cylinder (Sec. IV, eq. (8) at steady state) at
full valve opening u_max = 0.02 with a load that assists the motion up to |x3| = Ps,
v = Ka u_max gamma sqrt(2 Ps) / alpha = 0.947 * 0.02 * 7.28e8 * sqrt(2.06e7) / 1.51e10 = 4.1 m/s, rounded up
for the servovalve's overshoot (the simulated piston reached 3.1 m/s in real-time runs after a law reset)."""


@dataclass(frozen=True)
class PlausibilityConfig:
    """The checks' settings (the controller node's ``plausibility.*`` parameters)."""

    max_velocity: float = spec(
        PAPER_MAX_VELOCITY,
        unit="m/s",
        low=0.0,
        description="jump check: the piston's velocity limit; a position that moves farther between two "
        "samples than this allows is a fault (0: off)",
    )
    jump_tolerance: float = spec(
        1e-4,
        unit="m",
        low=0.0,
        description="jump check: added to max_velocity * dt for the sensor's noise and resolution",
    )
    frozen_time_s: float = spec(
        0.02,
        unit="s",
        low=0.0,
        description="frozen check: a position bit-identical this long while the valve is commanded open "
        "is a fault (0: off)",
    )
    frozen_min_command: float = spec(
        0.002,
        unit="-",
        low=0.0,
        description="frozen check: the valve counts as open while |u| is at least this",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


class Plausibility:
    """The two checks of the module docstring on one piston position stream."""

    def __init__(self, config: PlausibilityConfig | None = None) -> None:
        self._config = config if config is not None else PlausibilityConfig()
        self._x = 0.0
        self._t: float | None = None
        self._open_since: float | None = None
        self._frozen = False
        self._reason = ""
        self._jumps = 0
        self._frozen_total = 0

    @property
    def config(self) -> PlausibilityConfig:
        """The settings in force."""
        return self._config

    def reconfigure(self, config: PlausibilityConfig) -> None:
        """New settings from the next sample on (a frozen fault found stays until the reading changes)."""
        self._config = config
        if config.frozen_time_s <= 0.0:
            self._frozen = False
            self._open_since = None

    @property
    def reason(self) -> str:
        """Why the newest sample is implausible (empty: it is plausible)."""
        return self._reason

    @property
    def jumps(self) -> int:
        """Samples found to jump so far."""
        return self._jumps

    @property
    def frozen_total(self) -> int:
        """Frozen stretches found so far."""
        return self._frozen_total

    def observe(self, stamp: float, position: float, command: float) -> str:
        """The piston sample (``stamp`` [s], ``position`` [m]) with the last command ``command`` [-] sent
        before it: why it is implausible (empty string: it is not). A sample stamped at or before the
        previous one (a lockstep re-send, a driver's clock step) keeps the previous verdict, or starts
        afresh if older."""
        last_t, last_x = self._t, self._x
        if last_t is not None and stamp == last_t:
            return self._reason
        self._t, self._x = stamp, position
        if last_t is None or stamp < last_t:
            self._open_since, self._frozen, self._reason = None, False, ""
            return ""
        config = self._config
        reason = ""
        if config.max_velocity > 0.0:
            dt = stamp - last_t
            allowed = config.max_velocity * dt + config.jump_tolerance
            moved = abs(position - last_x)
            if moved > allowed:
                self._jumps += 1
                reason = (
                    f"position jumped {moved * 1e3:.3f} mm in {dt * 1e3:.1f} ms "
                    f"(at most {allowed * 1e3:.3f} mm at {config.max_velocity:g} m/s)"
                )
        if position != last_x:
            self._frozen, self._open_since = False, None
        elif self._frozen:
            reason = reason or self._frozen_reason(stamp)
        elif config.frozen_time_s > 0.0 and abs(command) >= config.frozen_min_command:
            if self._open_since is None:
                self._open_since = last_t
            if stamp - self._open_since >= config.frozen_time_s - 1e-9:
                self._frozen = True
                self._frozen_total += 1
                reason = reason or self._frozen_reason(stamp)
        else:
            self._open_since = None
        self._reason = reason
        return reason

    def _frozen_reason(self, stamp: float) -> str:
        since = self._open_since if self._open_since is not None else stamp
        return (
            f"position frozen at {self._x * 1e3:.4f} mm for {(stamp - since) * 1e3:.1f} ms "
            f"with the valve open (|u| >= {self._config.frozen_min_command:g})"
        )
