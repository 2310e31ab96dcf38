"""The controller's per-period work without rclpy: an input latch and one step.

:class:`Latch` holds what the inputs left: the newest accepted piston, pressure and spool samples,
each input's arrival on the steady clock, the inputs whose last message was rejected (counted and
logged), and the reference (lockstep: the newest few by stamp, they may arrive before their step).
:class:`Cycle` owns the latch and the step's state (the law, the watchdog, the plausibility check,
the envelope, the e-stop latch it is handed, the loop statistics, the log) and has the one step,
:meth:`Cycle.tick`: the time and the latch in, the command (handed to ``emit``) and the log row out.
Every trigger of the node is a thin caller of it: the lockstep event (:meth:`Cycle.lockstep_due`),
the sensor event of ``timing: sensor`` (:meth:`Cycle.sensor_due`) and its fill-in timer
(:meth:`Cycle.fill_in_due`), the real-time tick, the container's period. The watchdog is asked
once per step, in the step.

The node (:mod:`eh_controller.node`) parses the messages (:mod:`eh_msgs_py.conversions`), hands the
parsed samples (or rejections) to the latch, calls the step and publishes what it emits; this module
imports no rclpy (a test runs it in a process without it). Times: ``now`` is the sim time in lockstep,
the steady clock in real time; stamps are ROS time (``ros_now``, the node's clock).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from eh_controller.core.base import SAFE_COMMAND, Controller
from eh_controller.core.envelope import Envelope, EnvelopeConfig
from eh_controller.core.estop import EStopLatch
from eh_controller.core.plausibility import Plausibility, PlausibilityConfig
from eh_controller.core.steplog import StepLog
from eh_controller.core.watchdog import Action, Decision, Event, Watchdog, WatchdogConfig
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.robot_description import JointLimits
from eh_msgs_py.samples import Command, Measurement, ReferenceSample

SENSORS = ("joint_states", "load_pressure", "spool")
INPUTS = (*SENSORS, "reference")
REFERENCE_BUFFER = 128
"""Lockstep: how many reference samples (by stamp) are kept for steps still to come."""
MAX_ALIGN_S = 0.1
"""Real time: the largest stamp difference over which the reference is moved to the measurement's
stamp; beyond it (a clock step between the reference's and the driver's stamps) it is used as sampled."""
MAX_ALIGN_NS = round(MAX_ALIGN_S * 1e9)


def steady_now() -> float:
    """Steady-clock time [s] (CLOCK_MONOTONIC; as ``eh_msgs_py.runtime.clocks.steady_now``, which imports
    rclpy): arrivals, periods and ages only, never a stamp."""
    return time.monotonic_ns() * 1e-9


def stamp_ns(seconds: float) -> int:
    """A stamp [s] as integer nanoseconds (the key that matches samples of one period)."""
    return round(seconds * 1e9)


class Logger(Protocol):
    """What the core logs through (rclpy's node logger is one: ``throttle_duration_sec`` and all)."""

    def info(self, message: str, **kwargs: Any) -> Any: ...

    def warning(self, message: str, **kwargs: Any) -> Any: ...

    def error(self, message: str, **kwargs: Any) -> Any: ...


class Rejections(Protocol):
    """Where rejected messages are counted (``eh_msgs_py.validation.RejectionCounter``)."""

    def add(self, topic: str, rejection: conv.Rejection) -> None: ...


Emit = Callable[[Command, Measurement | None, ReferenceSample | None], None]
"""Publishes a command; with the measurement and the (aligned) reference it answers (None: none)."""


class Latch:
    """The inputs' newest accepted samples, their arrivals, the rejections, the reference buffer."""

    def __init__(self, lockstep: bool, rejections: Rejections, logger: Logger) -> None:
        self.lockstep = lockstep
        self.rejections = rejections
        self.logger = logger
        self.piston: conv.PistonSample | None = None
        self.pressure: conv.PressureSample | None = None
        self.spool: conv.SpoolSample | None = None
        self.reference: ReferenceSample | None = None
        self.references: dict[int, ReferenceSample] = {}
        """Lockstep: references by stamp [ns], the newest :data:`REFERENCE_BUFFER`."""
        self.invalid: dict[str, conv.Rejection] = {}
        """Input -> why its last message was rejected (until its next valid one)."""
        self.arrival = dict.fromkeys(INPUTS, 0.0)
        """Steady-clock arrival time [s] of each input's newest accepted message (0: none yet)."""
        self.implausible = ""
        """Why the newest piston sample is implausible (empty: it is not)."""
        self.stamp_offset = math.nan
        """Real time: the newest joint_states stamp minus the local ROS time at its arrival [s]."""
        self.sensor_arrivals = 0
        """Sensor messages accepted since the last sensor step."""
        self.inputs_handled = 0
        """Input messages taken so far (the deadline loop polls again at once while this grows)."""

    def accept(self, topic: str, parsed: object) -> bool:
        """Count one message of ``topic``; a rejection marks the input invalid (logged, throttled)."""
        self.inputs_handled += 1
        if isinstance(parsed, conv.Rejection):
            self.rejections.add(topic, parsed)
            self.invalid[topic] = parsed
            self.logger.warning(f"{topic} rejected: {parsed}", throttle_duration_sec=1.0)
            return False
        self.invalid.pop(topic, None)
        self.arrival[topic] = steady_now()
        if topic != "reference":
            self.sensor_arrivals += 1
        return True

    def take_pressure(self, parsed: conv.PressureSample | conv.Rejection) -> bool:
        """A load_pressure message; True if accepted."""
        if not self.accept("load_pressure", parsed):
            return False
        assert isinstance(parsed, conv.PressureSample)
        self.pressure = parsed
        return True

    def take_spool(self, parsed: conv.SpoolSample | conv.Rejection) -> bool:
        """A spool message; True if accepted."""
        if not self.accept("spool", parsed):
            return False
        assert isinstance(parsed, conv.SpoolSample)
        self.spool = parsed
        return True

    def take_reference(self, parsed: ReferenceSample | conv.Rejection) -> bool:
        """A reference message; True if accepted (lockstep: kept by stamp for its step)."""
        if not self.accept("reference", parsed):
            return False
        assert isinstance(parsed, ReferenceSample)
        if self.lockstep:
            self.references[stamp_ns(parsed.stamp)] = parsed
            while len(self.references) > REFERENCE_BUFFER:
                del self.references[next(iter(self.references))]
        else:
            self.reference = parsed
        return True

    def complete_stamp(self) -> int | None:
        """The stamp [ns] of the piston, pressure and spool samples when all three share it, else None."""
        if self.piston is None or self.pressure is None or self.spool is None:
            return None
        t_ns = stamp_ns(self.piston.stamp)
        same = stamp_ns(self.pressure.stamp) == t_ns and stamp_ns(self.spool.stamp) == t_ns
        return t_ns if same else None

    def stamps(self) -> dict[str, float | None]:
        """What the watchdog checks (None: no sample yet): in lockstep each input's newest stamp [s]
        (sim time); in real time its arrival time on the steady clock [s], immune to clock steps."""
        piston, pressure, spool, reference = self.piston, self.pressure, self.spool, self.reference
        if self.lockstep:
            return {
                "joint_states": None if piston is None else piston.stamp,
                "load_pressure": None if pressure is None else pressure.stamp,
                "spool": None if spool is None else spool.stamp,
                "reference": None if reference is None else reference.stamp,
            }
        arrival = self.arrival
        return {
            "joint_states": None if piston is None else arrival["joint_states"],
            "load_pressure": None if pressure is None else arrival["load_pressure"],
            "spool": None if spool is None else arrival["spool"],
            "reference": None if reference is None else arrival["reference"],
        }

    def newest_arrival(self) -> float:
        """Steady time [s] the newest sensor message arrived (0.0: none yet)."""
        return max(self.arrival["joint_states"], self.arrival["load_pressure"], self.arrival["spool"])


@dataclass
class CycleSettings:
    """What the step needs of the node's parameters."""

    lockstep: bool
    period: float
    """The control period [s] (the law's sample time)."""
    align_reference: bool = True
    """Real time: the law gets the reference moved to the measurement's stamp."""
    keep_log: bool = False
    """Keep a log row per step (``log_path``)."""


class Cycle:
    """The latch and the step of one controller (see the module docstring)."""

    def __init__(
        self,
        law: Controller,
        u_max: float,
        settings: CycleSettings,
        *,
        watchdog: WatchdogConfig,
        plausibility: PlausibilityConfig,
        joint_limits: JointLimits,
        envelope: EnvelopeConfig,
        estop: EStopLatch,
        logger: Logger,
        rejections: Rejections,
        emit: Emit,
        ros_now: Callable[[], float],
    ) -> None:
        self.law = law
        self.u_max = u_max
        self.settings = settings
        self.watchdog = Watchdog(watchdog)
        self.plausibility = Plausibility(plausibility)
        self.envelope = Envelope(joint_limits, envelope, u_max=u_max)
        self.estop = estop
        self.logger = logger
        self.emit = emit
        self.ros_now = ros_now
        self.latch = Latch(settings.lockstep, rejections, logger)
        self.stats = diag.LoopStats(settings.period, deadlines=not settings.lockstep)
        self.log = StepLog()
        self.last_command: Command | None = None
        self.last_command_ns = -1
        """The stamp [ns] of the last step's time (-1: none): lockstep answers a repeat with its command."""
        self.answered_ns = -1
        """timing sensor: the newest complete sample stamp [ns] stepped for."""
        self.last_sensor_step = 0.0
        self.timer_steps = 0
        """timing sensor: steps the fill-in timer made."""
        self.data_good = False
        """The last step's data were good (the watchdog's verdict)."""
        self.report_now = False
        """A state change to report on /diagnostics at once (the envelope's); the node clears it."""

    # --- the latch's piston input and the triggers ------------------------------------------------

    def take_piston(self, parsed: conv.PistonSample | conv.Rejection, window_now: float | None) -> bool:
        """A joint_states message; True if accepted. The plausibility check sees it with the command in
        force; ``window_now``: the local ROS time it was checked against (None: lockstep)."""
        latch = self.latch
        if not latch.accept("joint_states", parsed):
            return False
        assert isinstance(parsed, conv.PistonSample)
        latch.piston = parsed
        u = self.last_command.u if self.last_command is not None else SAFE_COMMAND
        latch.implausible = self.plausibility.observe(parsed.stamp, parsed.position, u)
        if window_now is not None:
            latch.stamp_offset = parsed.stamp - window_now
        return True

    def answered(self, t_ns: int | None) -> Command | None:
        """Lockstep: the command already sent for the sample stamped ``t_ns`` (a repeat of it), else None."""
        if t_ns is not None and t_ns == self.last_command_ns and self.last_command is not None:
            return self.last_command
        return None

    def lockstep_due(self) -> float | None:
        """Lockstep: the time of the step that is due (the three sensor samples share a stamp newer than
        the last command, and the reference of that stamp is in), its reference latched; else None."""
        latch = self.latch
        t_ns = latch.complete_stamp()
        if t_ns is not None and t_ns > self.last_command_ns and t_ns in latch.references:
            assert latch.piston is not None
            latch.reference = latch.references[t_ns]
            return latch.piston.stamp
        return None

    def sensor_due(self, now: float) -> bool:
        """Real time, event-driven (``timing: sensor``, the container's cycle): a step is due at steady
        time ``now`` when the three samples of a new stamp are in.

        The command then answers the newest sample within the round trip through the node (a plant
        that applies commands at its next period gets it before that period far more often than from
        a free-running tick, whose phase to the sensor stream is left to chance).
        """
        t_ns = self.latch.complete_stamp()
        # Answered already, or older (out of order); a stamp more than MAX_ALIGN_S back is a step
        # of the driver's clock, and answered.
        if t_ns is None or self.answered_ns - MAX_ALIGN_NS < t_ns <= self.answered_ns:
            return False
        self.answered_ns = t_ns
        self.last_sensor_step = now
        self.latch.sensor_arrivals = 0
        return True

    def fill_in_due(self, now: float) -> bool:
        """``timing: sensor``'s timer at steady time ``now``: a step is due only when no sensor step came
        for 1.5 periods (the watchdog then sees the silence, the safe command goes out)."""
        if now - self.last_sensor_step <= 1.5 * self.settings.period:
            return False
        self.timer_steps += 1
        return True

    # --- the step -------------------------------------------------------------------------------------

    def restart(self, joint_limits: JointLimits) -> None:
        """Activation: the law from a reset state, the watchdog from ``init``, the envelope anew."""
        self.law.reset()
        self.watchdog = Watchdog(self.watchdog.config)
        self.envelope = Envelope(joint_limits, self.envelope.config, u_max=self.u_max)
        self.answered_ns = -1

    def safe(self) -> Command:
        """Emit the safe command (u = 0, spool centred) once. Stamped with the ROS time in real time,
        with the last command's stamp (sim time) in lockstep."""
        if self.settings.lockstep:
            stamp = self.last_command.stamp if self.last_command is not None else 0.0
        else:
            stamp = self.ros_now()
        command = Command(stamp, SAFE_COMMAND)
        self.emit(command, None, None)
        self.last_command = command
        return command

    def tick(self, now: float) -> Command | None:
        """The step at ``now`` [s]: the command emitted (None: none this time, a stale recheck holds the
        last one); never raises on data: an error in the step emits the safe command (logged)."""
        try:
            return self._step(now)
        except Exception as err:
            self.logger.error(f"control step failed ({err!r}): safe command", throttle_duration_sec=1.0)
            self.law.hold()
            return self.safe()

    def _log_event(self, event: Event | None, note: str) -> None:
        """Log a transition the watchdog reported (faults as errors, at most once a second)."""
        if event is Event.FAULT:
            self.logger.error(note, throttle_duration_sec=1.0)
        elif event is Event.RESUMED:
            self.logger.info(note, throttle_duration_sec=1.0)
        elif event is Event.RESET:
            self.logger.info(note)

    def _step(self, now: float) -> Command | None:
        start = time.perf_counter()
        latch = self.latch
        invalid: Mapping[str, object] = latch.invalid
        if latch.implausible:
            # A plausibility fault is the sensor's: the watchdog treats it as an invalid joint_states.
            invalid = {"joint_states": latch.implausible, **invalid}
        decision = self.watchdog.tick(now, latch.stamps(), invalid)
        self.data_good = decision.data_good
        if self.estop.latched:
            # E-stop: the safe command every period, the law held (the watchdog still judges the data).
            decision = Decision(Action.SAFE, "e-stop", hold=True, data_good=decision.data_good)
        elif decision.action is Action.STEP and self.estop.take_reset():
            decision = Decision(Action.STEP, reset=True, data_good=True, note="e-stop reset: law reset")
        if decision.action is Action.DEFER:
            # Nothing emitted: the plant holds the last command until the next check.
            self.stats.tick(start, time.perf_counter() - start)
            if self.settings.keep_log:
                held = self.last_command.u if self.last_command is not None else SAFE_COMMAND
                self.log.row(now, held, False, None, latch.reference, math.nan)
            return None
        measurement: Measurement | None = None
        reference = latch.reference
        law_input: tuple[Measurement, ReferenceSample] | None = None
        u, ok = SAFE_COMMAND, False
        if decision.data_good:
            piston, sampled = latch.piston, latch.reference
            assert piston is not None
            assert latch.pressure is not None
            assert latch.spool is not None
            assert sampled is not None
            # x = (x1, x2, x3, x4): piston position and velocity, load pressure, spool (the state of (8)).
            measurement = conv.combine_measurement(piston, latch.pressure, latch.spool)
            # The law's z1 = x1 - r (11) needs r at the instant x1 was measured; in real time the
            # reference ticks on its own, so its newest sample is shifted there. The log always holds
            # the shifted r, so its error is the tracking error whichever the law used.
            reference = sampled
            if not self.settings.lockstep and abs(piston.stamp - sampled.stamp) <= MAX_ALIGN_S:
                reference = sampled.at(piston.stamp)
            law_input = (measurement, reference if self.settings.align_reference else sampled)
        if decision.action is Action.STEP:
            assert law_input is not None
            if decision.reset:
                self.law.reset()
            self._log_event(decision.event, decision.note)
            limit = self.envelope.step(law_input[0], law_input[1], self.settings.period)
            if limit.event:
                self.logger.warning(limit.event, throttle_duration_sec=1.0)
                self.report_now = True  # the state change on /diagnostics at once
            if limit.reference is None:
                # LIMIT: the envelope's braking command; the law's integrators held meanwhile.
                self.law.hold()
                decision = self.watchdog.law_result(now, True, "")
                u, ok = limit.u, True
            else:
                if limit.reset:
                    self.law.reset()
                # The law's step: u of (29)-(32) (or the PID), its |u| bounded by u0 as in (9).
                out = self.law.step(law_input[0], limit.reference)
                good = out.ok and math.isfinite(out.u)
                decision = self.watchdog.law_result(now, good, out.reason)
                if good:
                    u, ok = out.u, True
        if decision.action is Action.SAFE:
            self._log_event(decision.event, decision.note)
            if decision.hold:
                self.law.hold()
        if self.settings.lockstep:
            stamp = now
        else:
            # The command answers its measurement (ROS time); without one it is stamped now.
            stamp = self.ros_now() if measurement is None else measurement.stamp
        command = Command(stamp, u)
        self.emit(command, measurement, reference)
        done = time.perf_counter()
        self.last_command = command
        self.last_command_ns = stamp_ns(now)
        self.stats.tick(start, done - start)
        newest = latch.newest_arrival()
        if ok and newest > 0.0:
            self.stats.latency(steady_now() - newest)
        if self.settings.keep_log:
            stamp_s = latch.piston.stamp if latch.piston is not None else math.nan
            self.log.row(now, u, ok, measurement, reference, stamp_s)
        return command
