"""Decimated views of the loop for live watching (Foxglove): topics, layout of the messages, the decimator.

Pure (no rclpy): the controller node publishes what :class:`ViewDecimator` returns, ``eh-live``
relays it, the tests check it against a bag's 1 kHz data with the same functions.

The views (relative names, under the loop's namespace like the contract topics):

- ``view/tracking`` (100 Hz) sensor_msgs/msg/JointState: ``r``, ``x1`` (piston) and ``e = x1 - r``
  [m] as min / max / last over a 10 ms window; ``view/valve``: ``u`` [-] and ``x4`` (spool) [m];
  ``view/pressure``: ``x3`` (differential load pressure P_L) [Pa]. ``name`` says what each entry of
  ``position`` is (``r.min``, ``r.max``, ``r.last``, ...), the last entry ``samples`` is the number of
  control steps in the window; ``header.stamp`` is the stamp of the window's last sample. The min and
  the max of a window hold every sample of it, so a 1 ms spike is never hidden by the decimation.
- ``view/state`` (10 Hz, and at each lifecycle transition) diagnostic_msgs/msg/DiagnosticArray, one
  status whose values are the loop's states as strings (:data:`STATE_KEYS`: lifecycle, watchdog, the
  fault reason, the e-stop latch and the envelope's state); a State Transitions panel plots
  ``.status[0].values[:]{key=="watchdog"}.value``.
- ``view/loop`` (10 Hz) sensor_msgs/msg/JointState: the loop statistics of /diagnostics as numbers
  (:data:`LOOP_KEYS`, NaN when a window has none), for plotting.

A window is 10 ms of the measurement's stamps (:func:`window_of`, aligned to multiples of 10 ms),
not 10 steps: a window with missing steps (a fault, a lost sample) says so in ``samples``. It is
published when the first sample of a later window arrives (at most one period later); a sample that
goes back in time (a clock step) closes the window too.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from eh_msgs_py import cdr
from eh_msgs_py.topics import Topic

WINDOW_S = 0.01
"""Length of an envelope window [s] (100 Hz views of the 1 kHz loop)."""
STATE_PERIOD_S = 0.1
"""Period of view/state and view/loop [s] (the controller's /diagnostics period, 10 Hz by default)."""
STATS = ("min", "max", "last")
"""What each signal of an envelope view carries, in this order."""
SAMPLES = "samples"
"""The last entry of an envelope view: the number of control steps in the window."""

TRACKING = Topic(
    "view/tracking",
    "sensor_msgs/msg/JointState",
    1.0 / WINDOW_S,
    "controller",
    "r, x1, e = x1 - r [m]: min, max, last per 10 ms window; samples",
)
VALVE = Topic(
    "view/valve",
    "sensor_msgs/msg/JointState",
    1.0 / WINDOW_S,
    "controller",
    "u [-], x4 spool [m]: min, max, last per 10 ms window; samples",
)
PRESSURE = Topic(
    "view/pressure",
    "sensor_msgs/msg/JointState",
    1.0 / WINDOW_S,
    "controller",
    "x3 load pressure P_L [Pa]: min, max, last per 10 ms window; samples",
)
STATE = Topic(
    "view/state",
    "diagnostic_msgs/msg/DiagnosticArray",
    1.0 / STATE_PERIOD_S,
    "controller",
    "the loop's states as strings (lifecycle, watchdog, fault reason)",
)
LOOP = Topic(
    "view/loop",
    "sensor_msgs/msg/JointState",
    1.0 / STATE_PERIOD_S,
    "controller",
    "loop statistics of /diagnostics as numbers",
)
ENVELOPE_TOPICS = (TRACKING, VALVE, PRESSURE)
VIEW_TOPICS = (TRACKING, VALVE, PRESSURE, STATE, LOOP)

SIGNALS: dict[str, tuple[str, ...]] = {
    TRACKING.name: ("r", "x1", "e"),
    VALVE.name: ("u", "x4"),
    PRESSURE.name: ("x3",),
}
"""The signals of each envelope view, in the order of :meth:`ViewDecimator.add`'s arguments."""
ALL_SIGNALS = ("r", "x1", "e", "u", "x4", "x3")
_COLUMNS = {name: tuple(ALL_SIGNALS.index(s) for s in signals) for name, signals in SIGNALS.items()}

STATE_KEYS = ("lifecycle", "watchdog", "fault", "estop", "envelope")
"""The values of view/state, in this order (the e-stop latch and the envelope's state of issue 29 among
them). To add a state, give the node's state mapping one more key: the view carries every key it is
given, these first."""
LOOP_KEYS = (
    "ticks",
    "missed_deadlines",
    "ticks_total",
    "missed_deadlines_total",
    "period_mean_s",
    "jitter_p99_s",
    "jitter_max_s",
    "compute_mean_s",
    "compute_max_s",
    "latency_p50_s",
    "latency_p99_s",
    "faults_total",
    "safe_ticks_total",
)
"""The entries of view/loop (keys of the controller's /diagnostics values), in this order."""


def entry_names(topic: Topic) -> tuple[str, ...]:
    """``name`` of an envelope view: ``signal.stat`` for each signal and stat, then ``samples``."""
    return (*(f"{s}.{stat}" for s in SIGNALS[topic.name] for stat in STATS), SAMPLES)


def entry_index(topic: Topic, signal: str, stat: str) -> int:
    """Where ``signal.stat`` is in the view's ``position`` (what a Foxglove message path indexes)."""
    return entry_names(topic).index(f"{signal}.{stat}")


def window_of(stamp: float) -> int:
    """The window [multiples of WINDOW_S] a sample stamped ``stamp`` [s] belongs to.

    The stamp as the controller holds it: ``sec + nanosec * 1e-9`` (:mod:`eh_msgs_py.conversions`).
    """
    return math.floor(stamp * (1.0 / WINDOW_S))


class JointStateEncoder:
    """CDR bytes (little endian) of a sensor_msgs/JointState with fixed names and only ``position``:
    one ``struct.pack`` a message (eh_msgs_py.cdr's layout)."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        packer, blocks = cdr._joint_state_layout(frame_id, self.names, (len(self.names), 0, 0))
        self._packer: struct.Struct = packer
        self._head: bytes = blocks[0]
        self._tail: tuple[bytes, ...] = tuple(blocks[1:])

    def encode(self, stamp: float, values: Sequence[float]) -> bytes:
        """The message stamped ``stamp`` [s] with ``position = values``."""
        total = round(stamp * 1e9)
        return self._packer.pack(
            b"\x00\x01\x00\x00", *divmod(total, 1_000_000_000), self._head, *values, *self._tail
        )


@dataclass(frozen=True, slots=True)
class Envelope:
    """One closed window: for each signal of :data:`ALL_SIGNALS` its min, max and last, the sample count,
    the window index (:func:`window_of`) and the last sample's stamp [s]."""

    window: int
    stamp: float
    samples: int
    minimum: tuple[float, ...]
    maximum: tuple[float, ...]
    last: tuple[float, ...]

    def values(self, topic: Topic) -> list[float]:
        """``position`` of ``topic``'s message (see :func:`entry_names`)."""
        low, high, last = self.minimum, self.maximum, self.last
        out: list[float] = []
        for i in _COLUMNS[topic.name]:
            out += (low[i], high[i], last[i])
        out.append(float(self.samples))
        return out


class ViewDecimator:
    """min / max / last of the loop's 1 kHz signals per 10 ms window of the measurement stamps.

    :meth:`add` once per control step that had a measurement: it appends the sample (a tuple, no
    arithmetic) and, when the sample opens a new window, returns the previous one as the three views'
    CDR messages. The reduction runs once per window (about 10 us for 10 samples).
    """

    def __init__(self) -> None:
        self._window: int | None = None
        self._stamp = 0.0
        self._rows: list[tuple[float, float, float, float, float, float]] = []
        self._encoders = {t.name: JointStateEncoder(entry_names(t)) for t in ENVELOPE_TOPICS}
        self.windows_total = 0
        """Windows closed so far."""

    def add(
        self, stamp: float, r: float, x1: float, u: float, x4: float, x3: float
    ) -> list[tuple[Topic, bytes]] | None:
        """One step's sample (its measurement's stamp [s]); the closed window's messages, or None."""
        window = math.floor(stamp * (1.0 / WINDOW_S))
        out = None
        if window != self._window:
            if self._rows:
                out = self.messages(self.close())
            self._window = window
        self._rows.append((r, x1, x1 - r, u, x4, x3))
        self._stamp = stamp
        return out

    def has_samples(self) -> bool:
        """The current window holds at least one sample."""
        return bool(self._rows)

    def close(self) -> Envelope:
        """The current window's envelope (the window is emptied); only when it has a sample."""
        rows = self._rows
        columns = list(zip(*rows, strict=True))
        envelope = Envelope(
            self._window if self._window is not None else 0,
            self._stamp,
            len(rows),
            tuple(map(min, columns)),
            tuple(map(max, columns)),
            rows[-1],
        )
        self._rows = []
        self.windows_total += 1
        return envelope

    def messages(self, envelope: Envelope) -> list[tuple[Topic, bytes]]:
        """The three envelope views of ``envelope`` as CDR bytes."""
        encoders = self._encoders
        stamp = envelope.stamp
        return [
            (topic, encoders[topic.name].encode(stamp, envelope.values(topic))) for topic in ENVELOPE_TOPICS
        ]


def envelope_of(samples: Sequence[Sequence[float]]) -> tuple[list[float], list[float], list[float]]:
    """(min, max, last) per column of ``samples`` (rows of one window, oldest first): the reference the
    tests compare the views with."""
    columns = list(zip(*samples, strict=True))
    return [min(c) for c in columns], [max(c) for c in columns], list(samples[-1])


def state_values(states: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The (key, value) pairs of view/state: :data:`STATE_KEYS` first (empty when absent), then any
    other key of ``states`` in its order (an e-stop, an envelope limit added later)."""
    out = [(key, str(states.get(key, ""))) for key in STATE_KEYS]
    out.extend((key, str(value)) for key, value in states.items() if key not in STATE_KEYS)
    return out


def loop_values(values: Mapping[str, object]) -> list[float]:
    """``position`` of view/loop from the controller's /diagnostics values (NaN where absent)."""
    out = []
    for key in LOOP_KEYS:
        value = values.get(key)
        number = isinstance(value, int | float) and not isinstance(value, bool)
        out.append(float(value) if number else math.nan)  # type: ignore[arg-type]
    return out
