"""What the nodes report on /diagnostics, and how to read it back.

Each node publishes one diagnostic_msgs/DiagnosticStatus per report
(default 10 Hz, on the steady clock) named the diagnostic_updater way,
``<node name>: <task>`` (:func:`status_name`; with the default node names
:data:`CONTROLLER_STATUS` ``controller_node: Control Loop``,
:data:`PLANT_STATUS` ``plant_sim_node: Plant Simulation``,
:data:`REFERENCE_STATUS` ``reference_node: Reference``), with ``hardware_id``
set: :data:`HARDWARE_ID_NONE` (``none``) for the nodes that drive no device,
:data:`PLANT_HARDWARE_ID` for the simulator standing in for the rig (a
hardware driver reports its device there). Statuses of bags recorded before
this naming (``eh_controller``, ``eh_plant_sim``, ``eh_reference``) are read
under the new names (:data:`LEGACY_STATUS_NAMES`), so the committed
reference bag still reads.
``level`` is OK, WARN (for example rejected messages in the window) or ERROR
(the watchdog holds the safe command; ``message`` says why). ``values``
carry the loop statistics under the keys below, in SI units (seconds),
formatted with ``repr`` so a reader gets the exact float back.

:class:`LoopStats` accumulates the statistics of a periodic loop: the period
between tick starts, its jitter, the compute time of a tick, missed
deadlines and the sensor-to-command latency. The bag tools parse the same
keys with :func:`parse_diagnostics` (attribute access only, so rosbags'
message objects work too).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from eh_msgs_py.conversions import seconds_to_stamp

CONTROLLER_TASK = "Control Loop"
PLANT_TASK = "Plant Simulation"
REFERENCE_TASK = "Reference"


def status_name(node_name: str, task: str) -> str:
    """``<node name>: <task>``, as diagnostic_updater names a task's status (without use_fqn)."""
    return f"{node_name}: {task}"


CONTROLLER_STATUS = status_name("controller_node", CONTROLLER_TASK)
PLANT_STATUS = status_name("plant_sim_node", PLANT_TASK)
REFERENCE_STATUS = status_name("reference_node", REFERENCE_TASK)
LEGACY_STATUS_NAMES = {
    "eh_controller": CONTROLLER_STATUS,
    "eh_plant_sim": PLANT_STATUS,
    "eh_reference": REFERENCE_STATUS,
}
"""Status names before the diagnostic_updater naming (older bags) -> the names of today."""

HARDWARE_ID_NONE = "none"
"""``hardware_id`` of a status that concerns no device (diagnostic_updater's convention)."""
PLANT_HARDWARE_ID = "eh_plant_sim"
"""``hardware_id`` of the simulator's status: the simulated rig."""

OK = 0
WARN = 1
ERROR = 2
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}

# Keys of the loop statistics (window = since the previous report).
KEY_TICKS = "ticks"
KEY_PERIOD_MEAN = "period_mean_s"
KEY_PERIOD_STD = "period_std_s"
KEY_JITTER_P99 = "jitter_p99_s"
KEY_JITTER_MAX = "jitter_max_s"
KEY_COMPUTE_MEAN = "compute_mean_s"
KEY_COMPUTE_MAX = "compute_max_s"
KEY_LATENCY_P50 = "latency_p50_s"
KEY_LATENCY_P99 = "latency_p99_s"
KEY_MISSED = "missed_deadlines"
KEY_MISSED_TOTAL = "missed_deadlines_total"
KEY_TICKS_TOTAL = "ticks_total"
KEY_REJECTED_TOTAL = "rejected_total"
KEY_REJECTED_PREFIX = "rejected."
KEY_SAFE_TICKS_TOTAL = "safe_ticks_total"
KEY_FAULT = "fault"
KEY_NODE = "node"
"""The reporting node's fully qualified name (``/eh/controller_node``): loops side by side in one domain
share /diagnostics and the status names, so a reader of one loop keeps the statuses of its namespace."""
KEY_MODE = "mode"
KEY_PROCESS_CPU = "process_cpu_s"
"""CPU time [s] (user + system, all threads) of the reporting process since it started."""
KEY_STALE_RECHECKS_TOTAL = "stale_rechecks_total"
"""Controller, real time: ticks that found a sample stale and held the last command for one more check."""
KEY_STALE_CLEARED_TOTAL = "stale_cleared_total"
"""Controller, real time: of those, how many found fresh data at the next check (a fault avoided)."""
KEY_TIMER_STEPS_TOTAL = "timer_steps_total"
"""Controller, ``timing: sensor``: steps the fallback timer made because no new complete sample came."""
KEY_COMMAND_TIMEOUTS_TOTAL = "command_timeouts_total"
"""Plant (real time): times the valve was centred because no command came for ``command_timeout_s``."""
KEY_LAST_CENTRED = "last_centred_steady_s"
"""Plant (real time): steady time [s, CLOCK_MONOTONIC] of the last such centring (-1: none yet)."""
KEY_LAST_COMMAND = "last_command_steady_s"
"""Plant (real time): steady time [s] the last valid command arrived (-1: none yet); the valve is centred
when :data:`KEY_LAST_CENTRED` is later."""
KEY_FAULT_SINCE = "fault_since_steady_s"
"""Controller (real time): steady time [s, CLOCK_MONOTONIC] of the tick that entered the last fault and
published its first safe command (-1: no fault yet); a peer on the same machine compares it with its own
``time.monotonic()`` (the kill benchmark does)."""
KEY_LAST_SAMPLE = "last_sample_steady_s"
"""Controller (real time): steady time [s] the newest sensor message (joint_states, load_pressure,
spool) arrived (-1: none yet)."""
KEY_TICK_GAP_MAX = "tick_gap_max_s"
"""Plant (real time): longest interval [s] between two ticks of its loop in the reporting window."""
KEY_ESTOP = "estop"
"""Controller: the e-stop latch, ``clear``, ``engaged`` (the panel says true) or ``latched`` (released on
the panel, waiting for ``~/reset_estop``), as of the report."""
KEY_ESTOP_ENGAGED_TOTAL = "estop_engaged_total"
"""Controller: e-stop engagements so far."""
KEY_ESTOP_RESETS_TOTAL = "estop_resets_total"
"""Controller: accepted e-stop resets so far."""
KEY_PLAUSIBILITY_JUMPS_TOTAL = "plausibility_jumps_total"
"""Controller: piston samples that moved farther than the velocity limit allows (a sensor fault)."""
KEY_PLAUSIBILITY_FROZEN_TOTAL = "plausibility_frozen_total"
"""Controller: stretches of a bit-identical piston position with the valve open (a sensor fault)."""
KEY_ENVELOPE = "envelope"
"""Controller: the envelope's state, ``tracking`` or ``limit`` (``off`` when disabled)."""
KEY_LIMIT_ENTRIES_TOTAL = "limit_entries_total"
"""Controller: times the envelope entered LIMIT (a position beyond a soft limit, a speed beyond the limit)."""
KEY_LIMIT_TIME_TOTAL = "limit_time_total_s"
"""Controller: time [s] spent in LIMIT (control periods in it times the period)."""
KEY_LIMITS_SOURCE = "limits_source"
"""Controller: where the stroke limits come from (robot_description topic or parameter, joint_limits.*)."""
ENVELOPE_LIMIT_KEYS = ("limit_lower_m", "limit_upper_m", "soft_lower_m", "soft_upper_m", "velocity_limit_m_s")
"""Controller: the limits in force: end stops, soft limits [m], velocity limit [m/s]."""
KEY_POSITION_MIN = "position_min_m"
"""Controller: the smallest measured piston position x1 so far [m] (closest approach to the lower stop)."""
KEY_POSITION_MAX = "position_max_m"
"""Controller: the largest measured piston position x1 so far [m] (the closest approach to the upper stop)."""
KEY_SPEED_MAX = "speed_max_m_s"
"""Controller: the largest measured piston speed |x2| so far [m/s]."""
COMMAND_DELAY_KEYS = (
    "command_delay_0_total",
    "command_delay_1_total",
    "command_delay_2_total",
    "command_delay_3plus_total",
)
"""Plant (real time): periods integrated with a command answering the sample 0, 1, 2, 3+ periods older
than the period's start. 0 is the timing of lockstep and the offline loop; each period more is a
period of command delay (``python -m eh_bringup.bench.delay``)."""


def _percentile(values: list[float], q: float) -> float:
    """Nearest-rank percentile (q in [0, 100]) of a non-empty list."""
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, math.ceil(q / 100.0 * len(ordered)) - 1))
    return ordered[index]


class LoopStats:
    """Timing of a periodic loop with nominal ``period`` [s], reported per window.

    Call :meth:`tick` once per tick with the steady-clock start time and the
    compute time; :meth:`latency` for each command with the time from the
    newest sensor arrival to its publication. A tick whose compute ends after
    the next tick's nominal start, or that starts more than half a period late
    (relative to the previous start), counts as a missed deadline.
    ``deadlines=False`` (lockstep: a step comes when the simulator sends it,
    there is no deadline) counts none; the periods are then the wall time per
    step.
    """

    def __init__(self, period: float, deadlines: bool = True) -> None:
        self.period = period
        self.deadlines = deadlines
        self.ticks_total = 0
        self.missed_total = 0
        self._last_start: float | None = None
        self._periods: list[float] = []
        self._computes: list[float] = []
        self._latencies: list[float] = []
        self._missed = 0

    def tick(self, start: float, compute: float) -> None:
        """Record one tick that started at ``start`` [s, steady] and took ``compute`` [s]."""
        self.ticks_total += 1
        missed = compute > self.period
        if self._last_start is not None:
            interval = start - self._last_start
            self._periods.append(interval)
            missed = missed or interval > 1.5 * self.period
        self._last_start = start
        self._computes.append(compute)
        if missed and self.deadlines:
            self._missed += 1
            self.missed_total += 1

    def latency(self, seconds: float) -> None:
        """Record a sensor-to-command latency [s]."""
        self._latencies.append(seconds)

    def restart_period(self) -> None:
        """Forget the previous tick start (after a pause the next interval is not a period)."""
        self._last_start = None

    def window(self) -> dict[str, float | int]:
        """Statistics since the previous call (then cleared), with the running totals."""
        out: dict[str, float | int] = {
            KEY_TICKS: len(self._computes),
            KEY_MISSED: self._missed,
            KEY_TICKS_TOTAL: self.ticks_total,
            KEY_MISSED_TOTAL: self.missed_total,
        }
        if self._periods:
            mean = sum(self._periods) / len(self._periods)
            out[KEY_PERIOD_MEAN] = mean
            out[KEY_PERIOD_STD] = math.sqrt(sum((p - mean) ** 2 for p in self._periods) / len(self._periods))
            jitter = [abs(p - self.period) for p in self._periods]
            out[KEY_JITTER_P99] = _percentile(jitter, 99.0)
            out[KEY_JITTER_MAX] = max(jitter)
        if self._computes:
            out[KEY_COMPUTE_MEAN] = sum(self._computes) / len(self._computes)
            out[KEY_COMPUTE_MAX] = max(self._computes)
        if self._latencies:
            out[KEY_LATENCY_P50] = _percentile(self._latencies, 50.0)
            out[KEY_LATENCY_P99] = _percentile(self._latencies, 99.0)
        self._periods.clear()
        self._computes.clear()
        self._latencies.clear()
        self._missed = 0
        return out


def _format(value: object) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def make_status(
    name: str, level: int, message: str, values: Mapping[str, object], hardware_id: str = HARDWARE_ID_NONE
) -> DiagnosticStatus:
    """A DiagnosticStatus with ``values`` as key/value strings (floats exact via repr).

    ``name`` as :func:`status_name` makes it; ``hardware_id`` is never empty.
    """
    if not hardware_id:
        raise ValueError(f"{name}: hardware_id must not be empty ({HARDWARE_ID_NONE!r} without a device)")
    status = DiagnosticStatus()
    status.level = bytes([level])
    status.name = name
    status.message = message
    status.hardware_id = hardware_id
    status.values = [KeyValue(key=key, value=_format(value)) for key, value in values.items()]
    return status


def in_namespace(status: StatusReport, namespace: str) -> bool:
    """Whether ``status`` comes from a node in ``namespace`` (a status without :data:`KEY_NODE`, from an
    older bag or another tool, is taken as the reader's)."""
    node = status.values.get(KEY_NODE)
    return node is None or node.rpartition("/")[0] == namespace.rstrip("/")


def make_array(stamp: float, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    """A DiagnosticArray stamped ``stamp`` [s] holding ``statuses``."""
    array = DiagnosticArray()
    array.header.stamp = seconds_to_stamp(stamp)
    array.status = list(statuses)
    return array


@dataclass(frozen=True)
class StatusReport:
    """One parsed DiagnosticStatus: name, level (0 OK, 1 WARN, 2 ERROR, 3 STALE), message, values."""

    name: str
    level: int
    message: str
    values: dict[str, str]
    hardware_id: str = ""

    def number(self, key: str) -> float | None:
        """``values[key]`` as a float, None when absent or not a number."""
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return None


def _level(raw: Any) -> int:
    if isinstance(raw, (bytes, bytearray)):
        return raw[0] if raw else 0
    return int(raw)


def parse_diagnostics(msg: Any) -> list[StatusReport]:
    """The statuses of a DiagnosticArray (rclpy or rosbags message object); old names as today's."""
    return [
        StatusReport(
            name=LEGACY_STATUS_NAMES.get(str(status.name), str(status.name)),
            level=_level(status.level),
            message=str(status.message),
            values={str(kv.key): str(kv.value) for kv in status.values},
            hardware_id=str(status.hardware_id),
        )
        for status in msg.status
    ]


__all__ = [
    "CONTROLLER_STATUS",
    "CONTROLLER_TASK",
    "ERROR",
    "HARDWARE_ID_NONE",
    "LEGACY_STATUS_NAMES",
    "LEVEL_NAMES",
    "OK",
    "PLANT_HARDWARE_ID",
    "PLANT_STATUS",
    "PLANT_TASK",
    "REFERENCE_STATUS",
    "REFERENCE_TASK",
    "WARN",
    "LoopStats",
    "StatusReport",
    "in_namespace",
    "make_array",
    "make_status",
    "parse_diagnostics",
    "status_name",
]
