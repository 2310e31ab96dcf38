"""The controller's watchdog: whether a tick may step the law, as a pure state machine (no rclpy).

The node owns time, messages and the law; this class owns the decision
that sits between them, so that it can be tested on plain numbers and the
node only feeds it what it has (each input's stamp, or none yet, and the
inputs whose last message was rejected) and acts on what comes back.

States (:class:`State`) and what a tick does in each:

- ``init``: no good law step yet (no data, or not all four inputs yet).
  The safe command is published; nothing is counted as a fault and the
  law is not held (it has nothing to hold). The first good step goes to
  ``running``.
- ``running``: the data is good and the law is stepped. A missing,
  invalid or stale sample (older than ``stale_timeout_s``), or a law that
  falls back (its step not ok, or a non-finite command), goes to
  ``fault``: the safe command (u = 0, spool centred) with the law's
  integrators held, one fault counted, its start time kept.
- the stale recheck (real time, ``stale_recheck``; still ``running``): a
  sample found stale while ``running`` is confirmed at the next check before the fault. When this process was
  held up, the fresh samples wait in its queue behind the tick that finds
  the old ones stale and are handled before the next check (README, "The
  ROS loop": in earlier runs the first good sample after about half of
  the trips was stamped before the trip). That tick publishes nothing:
  the plant holds the last command for at most one more period. A second
  stale check in a row, or any other fault, is the fault.
- own stalls (``own_stall_after_s`` > 0, real time): a sample's age does not
  count the time by which a gap between two of the watchdog's own ticks
  exceeded ``own_stall_after_s`` (a gap measured from the tick or the
  sample arrival before it, whichever is later). When the machine stalls
  the controller's process (seen on a VM: 10-90 ms with nothing else running), the driver
  and its sensors are usually held up with it, and their samples are old
  on resumption only because nobody ran; that is not a sensor fault, and
  the safe command it used to bring cost more than the stall (a 20 ms gap:
  7.3 against 2.8 mm, ``bench gaps``). Sensors that fall silent while the
  controller ticks on time are stale after ``stale_timeout_s`` as before;
  the safe command then comes at most the controller's own stall time
  later, a time in which it could not have published one anyway.
- ``fault``: the safe command while the data is bad. When it is good
  again: within ``reset_after_s`` of the fault's start (a scheduling
  glitch of a few periods) the law resumes at once with the integrators it
  held, which are still right; after a longer fault the plant has moved
  on, so the tick waits ``recovery_ticks`` good ticks (the safe command
  meanwhile, "recovering n/N"), then resets the law and re-engages it (the
  reference node re-engages from the current position after the same gap,
  so the error starts small). A fault during recovery starts the count
  again; it is the same fault (not counted twice, its start kept).

Every tick is one :meth:`Watchdog.tick`; when it says :attr:`Action.STEP`
the node steps the law (reset first if :attr:`Decision.reset`) and reports
the outcome with :meth:`Watchdog.law_result`. A :class:`Decision` says what
to publish, whether to hold the law's integrators, and carries at most one
:class:`Event` with the text for the node's log. The counters are what
/diagnostics reports. :meth:`Watchdog.reconfigure` swaps the configuration
at run time (the node's parameter callback) without touching the state.
"""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

from eh_msgs_py.params import spec, validate_fields


@dataclass(frozen=True)
class WatchdogConfig:
    """The watchdog's settings (the controller node's parameters of the same names)."""

    stale_timeout_s: float = spec(
        0.01, unit="s", low=0.0, low_inclusive=False, description="a sample older than this is stale"
    )
    recovery_ticks: int = spec(
        20, unit="-", low=0, description="good ticks before the law is reset after a long fault"
    )
    reset_after_s: float = spec(
        0.2,
        unit="s",
        low=0.0,
        description="a fault longer than this resets the law after recovery_ticks; a shorter one resumes "
        "at once with the integrators held",
    )
    stale_recheck: bool = spec(
        False, description="confirm a sample that just turned stale at the next check before the fault"
    )
    own_stall_after_s: float = spec(
        0.0,
        unit="s",
        low=0.0,
        description="a gap between the watchdog's own ticks longer than this is not counted in a sample's "
        "age (a stall that held up the controller and its sensors together is not a sensor fault); 0: off",
    )
    reference_timeout_s: float = spec(
        0.05,
        unit="s",
        low=0.0,
        low_inclusive=False,
        description="the reference is not a safety input: its newest sample is moved along its derivatives "
        "(ReferenceSample.at) for up to this long before the safe command",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


class State(enum.StrEnum):
    """Watchdog state, as /diagnostics reports it (a ``str``: ``State.RUNNING == "running"``)."""

    INIT = "init"
    RUNNING = "running"
    FAULT = "fault"


class Action(enum.Enum):
    """What the node does with a tick."""

    STEP = "step"
    """Step the law (reset it first if the decision says so), then report with ``law_result``."""
    COMMAND = "command"
    """The law's step was good: publish its command."""
    SAFE = "safe"
    """Publish the safe command (and hold the law's integrators if the decision says so)."""
    DEFER = "defer"
    """Publish nothing: a stale sample waits for the next check (the plant holds the last command)."""


class Event(enum.Enum):
    """A transition the node logs (the text is in :attr:`Decision.note`)."""

    FAULT = "fault"
    """running -> fault: an error, the safe command."""
    RESUMED = "resumed"
    """A brief fault is over: the law resumes with its held integrators."""
    RESET = "reset"
    """A long fault is over after ``recovery_ticks`` good ticks: the law is reset and re-engaged."""


@dataclass(frozen=True, slots=True)
class Decision:
    """The watchdog's answer for one tick (or for one law step).

    action: what to publish (:class:`Action`).
    reason: why the data cannot be used (empty unless ``SAFE``).
    reset: ``STEP`` only: reset the law before this step.
    hold: ``SAFE`` only: hold the law's integrators this period (not in
      ``init``, and not when the law already stepped and held them itself).
    data_good: the inputs passed the check (``STEP``, ``COMMAND``, a
      recovering tick or a law fall-back), so the node has a measurement to
      stamp the command with and to log, even when the command is the safe one.
    event: a transition to log, with its text in ``note``.
    """

    action: Action
    reason: str = ""
    reset: bool = False
    hold: bool = False
    data_good: bool = False
    event: Event | None = None
    note: str = ""


_STALL_MARKS = 64
"""Own stalls remembered for the sample ages (older samples are stale long since)."""

# The decisions of the steady states, made once (the node asks at 1 kHz).
_STEP = Decision(Action.STEP, data_good=True)
_COMMAND = Decision(Action.COMMAND, data_good=True)
_DEFER = Decision(Action.DEFER)
_RESUMED = Decision(
    Action.STEP,
    data_good=True,
    event=Event.RESUMED,
    note="data good again after a brief fault: law resumed, integrators held",
)


class Watchdog:
    """The state machine of the module docstring; one instance per controller."""

    def __init__(self, config: WatchdogConfig | None = None) -> None:
        self._config = config if config is not None else WatchdogConfig()
        self._state = State.INIT
        self._reason = "waiting for data"
        self._good_streak = 0
        self._fault_since = 0.0
        self._stale_pending = False
        self._faults_total = 0
        self._safe_ticks = 0
        self._stale_rechecks = 0
        self._stale_cleared = 0
        self._last_tick: float | None = None
        self._own_stall_total = 0.0
        self._stall_marks: deque[tuple[float, float]] = deque(maxlen=_STALL_MARKS)
        """(tick time, own stall total before that tick's gap) of the recent ticks that ended a stall."""

    # --- configuration and state --------------------------------------------------------------

    @property
    def config(self) -> WatchdogConfig:
        """The settings in force."""
        return self._config

    def reconfigure(self, config: WatchdogConfig) -> None:
        """New settings from the next tick on; state, counters and a running recovery are kept."""
        self._config = config

    @property
    def state(self) -> State:
        """``init``, ``running`` or ``fault`` (a recheck pending is still ``running``)."""
        return self._state

    @property
    def reason(self) -> str:
        """Why the last safe command was published (empty while running)."""
        return self._reason

    @property
    def good_streak(self) -> int:
        """Good ticks so far in the recovery from a long fault (0 outside one)."""
        return self._good_streak

    @property
    def fault_since(self) -> float:
        """When the current (or last) fault started [s], in the node's clock."""
        return self._fault_since

    @property
    def stale_pending(self) -> bool:
        """The last check found a sample just turned stale; the next one confirms or clears it."""
        return self._stale_pending

    @property
    def faults_total(self) -> int:
        """Transitions running -> fault (a fault during recovery is the same fault)."""
        return self._faults_total

    @property
    def safe_ticks(self) -> int:
        """Ticks that published the safe command (init and recovery included)."""
        return self._safe_ticks

    @property
    def stale_rechecks(self) -> int:
        """Stale samples whose fault was deferred to the next check."""
        return self._stale_rechecks

    @property
    def own_stall_total_s(self) -> float:
        """Time not counted in the samples' ages so far [s] (``own_stall_after_s``)."""
        return self._own_stall_total

    @property
    def stale_cleared(self) -> int:
        """Of those, the ones the next check found fresh again (no fault)."""
        return self._stale_cleared

    # --- the tick -----------------------------------------------------------------------------

    def check(self, now: float, stamps: Mapping[str, float | None], invalid: Mapping[str, object]) -> str:
        """Why the data cannot be used at ``now`` [s] (empty string: it can); changes nothing.

        ``stamps``: each input's newest sample stamp [s] (None: none yet), in
        the order the reasons name them; ``invalid``: input -> why its last
        message was rejected. An invalid input comes first, then a missing
        one, then a stale one (age ``now - stamp`` above ``stale_timeout_s``; for the input named
        ``reference``, above ``reference_timeout_s``).
        """
        for name, rejection in invalid.items():
            return f"invalid {name}: {rejection}"
        for name, stamp in stamps.items():
            if stamp is None:
                return f"no {name} yet"
            age = now - stamp - self._stalled_since(stamp)
            timeout = (
                self._config.reference_timeout_s if name == "reference" else self._config.stale_timeout_s
            )
            if age > timeout:
                return f"{name} stale: {age * 1e3:.1f} ms old > {timeout * 1e3:.1f} ms"
        return ""

    def tick(self, now: float, stamps: Mapping[str, float | None], invalid: Mapping[str, object]) -> Decision:
        """One tick at ``now`` [s] with the inputs as :meth:`check` takes them: what the node does.

        ``STEP`` (good data; the node then calls :meth:`law_result`),
        ``SAFE`` (bad data, or recovering) or ``DEFER`` (a stale recheck).
        """
        self._count_own_stall(now, stamps)
        fault = self.check(now, stamps, invalid)
        if self._defer_stale(fault):
            return _DEFER
        if fault:
            return self._enter_fault(fault, now, stepped=False)
        return self._recover(now)

    def law_result(self, now: float, ok: bool, reason: str = "") -> Decision:
        """The outcome of the law's step that :meth:`tick` asked for at ``now`` [s].

        ``ok``: the step was ok and its command finite; ``reason``: the law's
        own reason when not. ``COMMAND`` (running from now on) or ``SAFE``
        (the law fell back: a fault; not held, the law held itself).
        """
        if ok:
            self._state, self._reason, self._good_streak = State.RUNNING, "", 0
            return _COMMAND
        return self._enter_fault(f"law fell back: {reason or 'non-finite command'}", now, stepped=True)

    def _count_own_stall(self, now: float, stamps: Mapping[str, float | None]) -> None:
        """Add the part of the gap since this process last did anything (its last tick, or the newest
        sample it took in) beyond ``own_stall_after_s`` to the stall total."""
        allowance = self._config.own_stall_after_s
        last, self._last_tick = self._last_tick, now
        # A sample taken in since the last tick only shortens the gap: look at them for a long one only.
        if allowance <= 0.0 or last is None or now - last <= allowance:
            return
        last = max([last, *(stamp for stamp in stamps.values() if stamp is not None and stamp <= now)])
        if now - last <= allowance:
            return
        self._stall_marks.append((last, self._own_stall_total))
        self._own_stall_total += now - last - allowance

    def _stalled_since(self, stamp: float) -> float:
        """Own stall time [s] in the gaps that began at or after ``stamp`` (0 when off)."""
        stalled = 0.0
        total = self._own_stall_total
        for began, before in reversed(self._stall_marks):
            if began < stamp:
                break
            stalled = total - before
        return stalled

    def _defer_stale(self, fault: str) -> bool:
        """True when this check only found a sample turned stale and the next check confirms it first."""
        if not fault:
            if self._stale_pending:
                self._stale_cleared += 1
            self._stale_pending = False
            return False
        # A second stale check in a row, or any other fault, goes to the safe command.
        defer = self._config.stale_recheck and self._state is State.RUNNING and " stale: " in fault
        defer = defer and not self._stale_pending
        self._stale_pending = defer
        self._stale_rechecks += defer
        return defer

    def _recover(self, now: float) -> Decision:
        """Good data: step, resume after a brief fault, or count a good tick of the recovery."""
        if self._state is not State.FAULT:
            return _STEP
        config = self._config
        if now - self._fault_since <= config.reset_after_s:
            # A glitch of a few periods: the held integrators are still right, carry on.
            return _RESUMED
        self._good_streak += 1
        if self._good_streak < config.recovery_ticks:
            reason = f"recovering ({self._good_streak}/{config.recovery_ticks} good ticks)"
            return self._enter_fault(reason, now, stepped=False, recovering=True)
        note = f"data good for {config.recovery_ticks} ticks: law reset and re-engaged"
        return Decision(Action.STEP, reset=True, data_good=True, event=Event.RESET, note=note)

    def _enter_fault(self, fault: str, now: float, *, stepped: bool, recovering: bool = False) -> Decision:
        """A safe-command tick: the reason kept, integrators held unless the law stepped (and held)."""
        event: Event | None = None
        if not recovering:
            self._good_streak = 0
            if self._state is State.RUNNING:
                self._faults_total += 1
                self._fault_since = now
                event = Event.FAULT
            if self._state is not State.INIT:
                self._state = State.FAULT
        self._reason = fault
        self._safe_ticks += 1
        hold = self._state is State.FAULT and not stepped
        note = f"safe command: {fault}" if event is not None else ""
        data_good = stepped or recovering
        return Decision(Action.SAFE, fault, hold=hold, data_good=data_good, event=event, note=note)
