"""Read a bag chunk by chunk: memory flat in the bag's length (``eh-bag report``, ``eh-bag season``).

:func:`eh_bag.bagread.load_run` decodes a whole run into Python lists before it aligns it (about
1.5 MB per recorded second). Here the messages are taken in receive order, the control topics decoded
straight from their CDR bytes (:mod:`eh_msgs_py.cdr`, the nodes' own decoder, then the contract's
parsers: a value the node would reject is counted as rejected), and aligned on the controller's ticks
as :func:`eh_bag.align.align` does (each command takes, from every other stream, the first sample of
the newest stamp at or before its own) as soon as every stream has passed the tick: a command is final
once each stream holds a sample stamped at or after it (a topic's stamps do not go back). What is
kept between chunks is the last sample of each stream and the commands not yet final.

Per chunk of aligned rows the consumers accumulate:

- :class:`MetricsAccumulator`: :func:`eh_bag.metrics.tracking_metrics` as running sums (sum of e^2,
  max |e|, max |u|, saturated count, sum |du|), the same figures to rounding;
- :class:`DiagnosticsAccumulator`: the controller's per-window loop statistics (a few floats per
  report, 1 Hz: 230 kB for an 8 h run), the last running totals, the watchdog's level changes;
- :class:`eh_bag.identify.windows.WindowedIdentification`: the run cut into windows of
  :data:`IDENTIFY_WINDOW_S` on the tick grid, each identified as it fills (that module is where the
  stream meets identification: the stream imports nothing of it);
- a decimated copy of the trace for the figures (at most :data:`FIGURE_POINTS` rows).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.align import CSV_COLUMNS, STAMP_TOLERANCE_NS
from eh_bag.bagread import (
    ANALYSED_TOPICS,
    FloatArray,
    namespace_of,
    open_bag,
    progress_bar,
    select_connections,
    stamp_origin_ns,
)
from eh_bag.batchdecode import decode_batch
from eh_bag.metrics import SATURATION_TOLERANCE
from eh_msgs_py import cdr
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics as contract

CHUNK_TICKS = 20_000
"""Aligned rows per chunk handed to the consumers (20 s at 1 kHz, about 2 MB of columns)."""
FIGURE_POINTS = 20_000
"""Most rows kept for the figures (every k-th tick, k from the bag's command count)."""
IDENTIFY_WINDOW_S = 60.0
"""Length of the windows the identification fits [s]; a tail shorter than half a window joins the
window before it, so a run of up to 1.5 windows is fitted whole, as ``eh-bag identify`` fits it."""

_SOURCES = {
    contract.REFERENCE.name: contract.REFERENCE_NAMES,
    contract.JOINT_STATES.name: ("x1", "x2"),
    contract.LOAD_PRESSURE.name: ("x3",),
    contract.SPOOL.name: ("x4", "x5"),
}


@dataclass
class StreamRun:
    """What the stream learnt about the run besides the aligned rows (filled while reading)."""

    folder: Path
    namespace: str = contract.DEFAULT_NAMESPACE
    mode: str = "realtime"
    stamp_origin_ns: int = 0
    t_origin: float = 0.0
    """The stamp [s] (since :attr:`stamp_origin_ns`) that ``t`` counts from: 0 in lockstep, the
    first command's in real time (as :func:`eh_bag.align.stamp_origin`)."""
    topic_counts: dict[str, int] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    rejected: dict[str, dict[str, int]] = field(default_factory=dict)
    rows: int = 0
    u_max: float = math.inf
    watchdog_counts: dict[str, int] = field(default_factory=dict)
    accepted: dict[str, int] = field(default_factory=dict)
    """Messages of each control topic that passed the contract's checks."""
    """The controller's input bound from its first status (inf when not reported)."""
    dropped_out_of_order: int = 0
    """Commands stamped before a tick already emitted (the batch reader would sort them in)."""

    def count(self, topic: str, reason: str) -> None:
        per_topic = self.rejected.setdefault(topic, {})
        per_topic[reason] = per_topic.get(reason, 0) + 1


def parse_message(
    topic: contract.Topic, raw: Any, limits: conv.SensorLimits
) -> tuple[int, tuple[float, ...]] | str:
    """(header stamp [ns], values) of a control-topic message from its CDR bytes, or why it is not used."""
    try:
        msg: Any = (
            cdr.decode_fluid_pressure(raw) if topic is contract.LOAD_PRESSURE else cdr.decode_joint_state(raw)
        )
    except cdr.CdrError:
        return "undecodable (CdrError)"
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    values: tuple[float, ...]
    if topic is contract.JOINT_STATES:
        piston = conv.parse_piston(msg, limits)
        if isinstance(piston, conv.Rejection):
            return piston.reason
        values = (piston.position, math.nan if piston.velocity is None else piston.velocity)
    elif topic is contract.LOAD_PRESSURE:
        pressure = conv.parse_load_pressure(msg, limits)
        if isinstance(pressure, conv.Rejection):
            return pressure.reason
        values = (pressure.load_pressure,)
    elif topic is contract.SPOOL:
        spool = conv.parse_spool(msg, limits)
        if isinstance(spool, conv.Rejection):
            return spool.reason
        values = (spool.position, math.nan if spool.velocity is None else spool.velocity)
    elif topic is contract.SERVOVALVE_COMMAND:
        command = conv.parse_command(msg, limits)
        if isinstance(command, conv.Rejection):
            return command.reason
        values = (command.u,)
    else:
        reference = conv.parse_reference(msg, limits)
        if isinstance(reference, conv.Rejection):
            return reference.reason
        values = (reference.r, reference.r_d1, reference.r_d2, reference.r_d3, reference.r_d4)
    return stamp, values


class _Stream:
    """The pending samples of one source topic: stamps [ns since the origin] and value rows."""

    def __init__(self, width: int) -> None:
        self.width = width
        self.stamp_parts: list[np.ndarray] = []
        self.row_parts: list[np.ndarray] = []
        self.latest = -(1 << 62)

    def add(self, stamps: np.ndarray, rows: np.ndarray) -> None:
        if stamps.size:
            self.stamp_parts.append(stamps)
            self.row_parts.append(rows)
            self.latest = max(self.latest, int(stamps.max()))

    def take(self, ticks: np.ndarray) -> tuple[np.ndarray, FloatArray]:
        """(rows (len(ticks) x width) of the first sample of the newest stamp <= each tick (NaN: none),
        1.0 where that sample's stamp is the tick's); then keeps only that sample for the last tick
        and the samples after it."""
        out = np.full((ticks.size, self.width), math.nan)
        if not self.stamp_parts:
            return out, np.zeros(ticks.size)
        stamps = np.concatenate(self.stamp_parts)
        table = np.concatenate(self.row_parts)
        unique, first = np.unique(stamps, return_index=True)
        # Within the float-seconds rounding of the commands' stamps, as eh_bag.align.latest_at.
        position = np.searchsorted(unique, ticks + STAMP_TOLERANCE_NS, side="right") - 1
        found = position >= 0
        out[found] = table[first[position[found]]]
        exact = np.zeros(ticks.size)
        exact[found] = (np.abs(unique[position[found]] - ticks[found]) <= STAMP_TOLERANCE_NS).astype(float)
        last = int(ticks[-1])
        keep = stamps > last
        at = int(np.searchsorted(unique, last, side="right")) - 1
        if at >= 0:
            keep[first[at]] = True
        self.stamp_parts = [stamps[keep]]
        self.row_parts = [table[keep]]
        return out, exact


def _prescan(reader: Any, run: StreamRun, wanted: dict[str, contract.Topic]) -> None:
    """The stamp origin (the first stamp of each control topic) and the mode (the controller's first
    status, else /clock): both are needed before the first row's ``t``."""
    firsts: list[int] = []
    for connection in reader.connections:
        topic = wanted.get(connection.topic)
        if topic is None or topic is contract.DIAGNOSTICS or not connection.msgcount:
            continue
        for _, _, raw in reader.messages(connections=[connection]):
            parsed = parse_message(topic, raw, conv.SensorLimits())
            if not isinstance(parsed, str):
                firsts.append(parsed[0])
                break
    run.stamp_origin_ns = stamp_origin_ns(firsts)
    mode = ""
    diagnostics = [c for c in reader.connections if wanted.get(c.topic) is contract.DIAGNOSTICS]
    seen = 0
    # rosbags reads every connection when given none: no diagnostics topic, nothing to scan.
    for connection, _, raw in reader.messages(connections=diagnostics) if diagnostics else ():
        seen += 1
        try:
            msg = reader.deserialize(raw, connection.msgtype)
        except Exception:
            continue
        for report in diag.parse_diagnostics(msg):
            if report.name == diag.CONTROLLER_STATUS and diag.KEY_MODE in report.values:
                mode = report.values[diag.KEY_MODE]
                try:
                    run.u_max = float(report.values.get("u_max", "inf"))
                except ValueError:
                    run.u_max = math.inf
                break
        if mode or seen > 200:
            break
    if not mode:
        clock = run.topic_counts.get(contract.CLOCK.name, 0) or run.topic_counts.get(
            f"/{contract.CLOCK.name}", 0
        )
        mode = "lockstep" if clock else "realtime"
    run.mode = mode


DiagnosticsSink = Callable[[float, diag.StatusReport], None]


def iter_rows(
    bag: Path | str,
    run: StreamRun,
    *,
    chunk_ticks: int = CHUNK_TICKS,
    progress: bool = True,
    on_status: DiagnosticsSink | None = None,
) -> Iterator[dict[str, FloatArray]]:
    """The aligned trace of ``bag`` in chunks: :data:`CSV_COLUMNS` plus ``stamp`` [s since the origin]
    and, per source, ``exact_<topic>`` (1.0 where its sample carries the tick's stamp exactly).

    ``run`` is filled as the bag is read (namespace, mode, missing topics, rejections); every
    /diagnostics status goes to ``on_status`` with its header stamp [s since the origin]. BagError
    when the bag cannot be read.
    """
    folder = Path(bag)
    limits = conv.SensorLimits()
    with open_bag(folder) as reader:
        run.namespace = namespace_of(reader)
        wanted, connections = select_connections(
            reader, ANALYSED_TOPICS, run.namespace, run.topic_counts, run.missing, run.problems
        )
        _prescan(reader, run, wanted)
        origin = run.stamp_origin_ns
        streams = {t.name: _Stream(len(_SOURCES[t.name])) for t in wanted.values() if t.name in _SOURCES}
        commands: list[tuple[np.ndarray, np.ndarray]] = []
        pending = 0
        last_tick: int | None = None
        first_tick: int | None = None
        total = sum(c.msgcount for c in connections)
        bar = progress_bar(total if progress else 0, f"reading {folder.name}")

        def flush(final: bool) -> dict[str, FloatArray] | None:
            nonlocal commands, last_tick, first_tick, pending
            if not commands:
                return None
            horizon = min((s.latest for s in streams.values()), default=1 << 62)
            all_stamps = np.concatenate([c[0] for c in commands])
            all_u = np.concatenate([c[1] for c in commands])
            ready = np.ones(all_stamps.size, dtype=bool) if final else all_stamps <= horizon
            if not ready.any():
                return None
            stamps, u = all_stamps[ready], all_u[ready]
            commands = [(all_stamps[~ready], all_u[~ready])] if not ready.all() else []
            pending = int(np.count_nonzero(~ready))
            unique, index = np.unique(stamps, return_index=True)
            if last_tick is not None:
                later = unique > last_tick
                run.dropped_out_of_order += int(np.count_nonzero(~later))
                unique, index = unique[later], index[later]
            if not unique.size:
                return None
            if first_tick is None:
                first_tick = int(unique[0])
                run.t_origin = 0.0 if run.mode == "lockstep" else first_tick * 1e-9
            last_tick = int(unique[-1])
            stamp_s = (unique * 1e-9).astype(np.float64)
            columns: dict[str, FloatArray] = {"stamp": stamp_s, "t": stamp_s - run.t_origin, "u": u[index]}
            for source, names in _SOURCES.items():
                stream = streams.get(source)
                if stream is None:
                    for name in names:
                        columns[name] = np.full(unique.size, math.nan)
                    columns[f"exact_{source}"] = np.zeros(unique.size)
                    continue
                table, exact = stream.take(unique)
                for i, name in enumerate(names):
                    columns[name] = table[:, i]
                columns[f"exact_{source}"] = exact
            run.rows += int(unique.size)
            return columns

        sources = [name for name, t in wanted.items() if t is not contract.DIAGNOSTICS]
        batch: dict[str, list[bytes]] = {name: [] for name in sources}
        held = 0

        def decode() -> None:
            nonlocal held, pending
            for name, raws in batch.items():
                if not raws:
                    continue
                topic = wanted[name]
                stamps, values, reasons = decode_batch(topic, raws, limits, parse_message)
                good = np.fromiter((r is None for r in reasons), dtype=bool, count=len(reasons))
                for reason in reasons:
                    if reason is not None:
                        run.count(name, reason)
                stamps, values = stamps[good] - origin, values[good]
                run.accepted[name] = run.accepted.get(name, 0) + int(stamps.size)
                if topic is contract.SERVOVALVE_COMMAND:
                    commands.append((stamps, values[:, 0].copy()))
                    pending += int(stamps.size)
                else:
                    streams[topic.name].add(stamps, values)
                raws.clear()
            held = 0

        for connection, _, raw in reader.messages(connections=connections) if connections else ():
            bar.update(1)
            topic = wanted[connection.topic]
            if topic is contract.DIAGNOSTICS:
                try:
                    msg: Any = reader.deserialize(raw, connection.msgtype)
                except Exception as err:  # rosbags raises assorted errors on bytes that do not decode
                    run.count(connection.topic, f"undecodable ({type(err).__name__})")
                    continue
                if on_status is not None:
                    stamp_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                    for report in diag.parse_diagnostics(msg):
                        on_status((stamp_ns - origin) * 1e-9, report)
                continue
            batch[connection.topic].append(raw)
            held += 1
            if held >= 5 * chunk_ticks:
                decode()
                if pending >= chunk_ticks:
                    chunk = flush(pending >= 8 * chunk_ticks)  # a stream that stopped: do not wait
                    if chunk is not None:
                        yield chunk
        decode()
        bar.close()
        chunk = flush(True)
        if chunk is not None:
            yield chunk


# --- consumers ----------------------------------------------------------------------------------------


class MetricsAccumulator:
    """:func:`eh_bag.metrics.tracking_metrics` over t >= ``t_start``, chunk by chunk (running sums)."""

    def __init__(self, t_start: float, u_max: float = math.inf) -> None:
        self.t_start = t_start
        self.u_max = u_max
        self.count = 0
        self.sum_e2 = 0.0
        self.max_e = 0.0
        self.u_peak = 0.0
        self.saturated = 0
        self.sum_du = 0.0
        self.increments = 0
        self.last_u: float | None = None
        self.skipped = 0
        self.t_last = -math.inf
        self.stamps_head: list[float] = []

    def add(self, chunk: dict[str, FloatArray]) -> None:
        """Take one chunk of aligned rows (rows without reference or piston are left out, counted)."""
        if len(self.stamps_head) < 2001:
            self.stamps_head.extend(chunk["stamp"][: 2001 - len(self.stamps_head)].tolist())
        valid = ~(np.isnan(chunk["r"]) | np.isnan(chunk["x1"]))
        self.skipped += int(np.count_nonzero(~valid))
        if valid.any():
            self.t_last = max(self.t_last, float(np.max(chunk["t"][valid])))
        window = valid & (chunk["t"] >= self.t_start)
        if not window.any():
            return
        e = chunk["x1"][window] - chunk["r"][window]
        u = chunk["u"][window]
        self.count += int(e.size)
        self.sum_e2 += float(np.sum(e**2))
        self.max_e = max(self.max_e, float(np.max(np.abs(e))))
        self.u_peak = max(self.u_peak, float(np.max(np.abs(u))))
        if math.isfinite(self.u_max):
            self.saturated += int(np.count_nonzero(np.abs(u) >= self.u_max * (1.0 - SATURATION_TOLERANCE)))
        series = u if self.last_u is None else np.concatenate([[self.last_u], u])
        du = np.abs(np.diff(series))
        self.sum_du += float(du.sum())
        self.increments += int(du.size)
        self.last_u = float(u[-1])

    def result(self, period: float) -> dict[str, float]:
        """The metrics (the keys of tracking_metrics); ValueError for an empty window."""
        if self.count == 0:
            raise ValueError(
                f"no samples at t >= t_start = {self.t_start:g} s (run ends at {self.t_last:g} s)"
            )
        return {
            "rms_error_m": math.sqrt(self.sum_e2 / self.count),
            "max_error_m": self.max_e,
            "u_peak": self.u_peak,
            "saturated_fraction": self.saturated / self.count,
            "control_variation": self.sum_du / (self.increments * period) if self.increments else 0.0,
            "samples": float(self.count),
            "t_start": float(self.t_start),
        }


def control_period_of(stamps: list[float]) -> float:
    """Median spacing of the first command stamps [s] (the contract's period when there are too few)."""
    if len(stamps) < 2:
        return contract.CONTROL_PERIOD_S
    return float(np.median(np.diff(np.unique(np.asarray(stamps)))))


class DiagnosticsAccumulator:
    """The controller's statuses reduced as they come: window statistics, totals, level changes."""

    def __init__(self, window_keys: tuple[str, ...], total_keys: tuple[str, ...]) -> None:
        self.window_keys = window_keys
        self.total_keys = total_keys
        self.windows: dict[str, list[float]] = {k: [] for k in window_keys}
        self.totals: dict[str, float] = {}
        self.latest: dict[str, str] = {}
        self.events: list[tuple[float, int, str]] = []
        self.first_stamp: float | None = None
        self.statuses = 0
        self.last_envelope: diag.StatusReport | None = None
        """The newest status that carries the envelope's counters (eh-bag report's envelope section)."""

    def __call__(self, stamp: float, report: diag.StatusReport) -> None:
        if report.name != diag.CONTROLLER_STATUS:
            return
        self.statuses += 1
        if self.first_stamp is None or stamp < self.first_stamp:
            self.first_stamp = stamp
        for key in self.window_keys:
            value = report.number(key)
            if value is not None and math.isfinite(value):
                self.windows[key].append(value)
        for key in self.total_keys:
            value = report.number(key)
            if value is not None:
                self.totals[key] = value
        self.latest.update(report.values)
        if report.number(diag.KEY_LIMIT_TIME_TOTAL) is not None:
            self.last_envelope = report
        if not self.events or self.events[-1][1] != report.level:
            self.events.append((stamp, report.level, report.message))

    def timing(self) -> dict[str, dict[str, float]]:
        return {
            key: {"median": float(np.median(v)), "max": float(np.max(v)), "reports": len(v)}
            for key, v in self.windows.items()
            if v
        }

    def watchdog_counts(self) -> dict[str, int]:
        """How many level changes into WARN and into ERROR (the first OK is not a change)."""
        counts = {"watchdog_warn": 0, "watchdog_error": 0}
        for _, level, _ in self.events:
            if level == diag.WARN:
                counts["watchdog_warn"] += 1
            elif level == diag.ERROR:
                counts["watchdog_error"] += 1
        return counts


class Decimator:
    """Every ``step``-th aligned row, for the figures."""

    def __init__(self, expected_rows: int, points: int = FIGURE_POINTS) -> None:
        self.step = max(1, math.ceil(expected_rows / points))
        self.offset = 0
        self.parts: dict[str, list[FloatArray]] = {name: [] for name in ("stamp", *CSV_COLUMNS)}

    def add(self, chunk: dict[str, FloatArray]) -> None:
        n = chunk["t"].size
        index = np.arange((-self.offset) % self.step, n, self.step)
        for name, parts in self.parts.items():
            parts.append(chunk[name][index])
        self.offset = (self.offset + n) % self.step

    def trace(self) -> dict[str, FloatArray]:
        return {name: np.concatenate(parts) if parts else np.empty(0) for name, parts in self.parts.items()}
