"""``eh-bag report``: tracking metrics, loop timing, watchdog events, figures and CSV of a bag.

The tracking metrics are :func:`eh_bag.metrics.tracking_metrics`, the
definition ``eh-sim --json`` uses, over the aligned trace of
:mod:`eh_bag.align` (one row per controller tick). Loop timing and the
watchdog come from the controller's /diagnostics statuses: per-window
figures are summarised by their median and worst window, running totals by
their last value; every change of the controller's level (OK / WARN /
ERROR) is a watchdog event, timed like the trace (sim time in lockstep, since
the first command in real time: :func:`time_origin`). A missing topic is
named and whatever does not need it is still computed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.align import CSV_COLUMNS, align, control_period, run_mode, stamp_origin
from eh_bag.bagread import FloatArray, RunData, load_run
from eh_bag.metrics import tracking_metrics
from eh_bag.stream import (
    Decimator,
    DiagnosticsAccumulator,
    MetricsAccumulator,
    StreamRun,
    control_period_of,
    iter_rows,
)
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics as contract

WINDOW_KEYS = (
    diag.KEY_PERIOD_MEAN,
    diag.KEY_PERIOD_STD,
    diag.KEY_JITTER_P99,
    diag.KEY_JITTER_MAX,
    diag.KEY_COMPUTE_MEAN,
    diag.KEY_COMPUTE_MAX,
    diag.KEY_LATENCY_P50,
    diag.KEY_LATENCY_P99,
    diag.KEY_MISSED,
)
"""Per-report loop statistics (each over the window since the previous report)."""

TOTAL_KEYS = (
    diag.KEY_TICKS_TOTAL,
    diag.KEY_MISSED_TOTAL,
    diag.KEY_REJECTED_TOTAL,
    diag.KEY_SAFE_TICKS_TOTAL,
    "faults_total",
)
"""Running totals of the controller (the last report holds the run's figure)."""


@dataclass
class Report:
    """Everything ``eh-bag report`` computes; :meth:`document` is its JSON form."""

    bag: Path
    mode: str
    controller: str | None
    rows: int
    missing: list[str]
    problems: list[str]
    rejected: dict[str, dict[str, int]]
    metrics: dict[str, float] | None
    metrics_note: str
    loop_timing: dict[str, dict[str, float]]
    totals: dict[str, float]
    watchdog: list[dict[str, Any]]
    envelope: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)

    def document(self) -> dict[str, Any]:
        """The report as a JSON-serialisable mapping."""
        return {
            "bag": str(self.bag),
            "mode": self.mode,
            "controller": self.controller,
            "rows": self.rows,
            "missing_topics": self.missing,
            "problems": self.problems,
            "rejected": self.rejected,
            "metrics": self.metrics,
            "metrics_note": self.metrics_note,
            "loop_timing": self.loop_timing,
            "totals": self.totals,
            "watchdog_events": self.watchdog,
            "envelope": self.envelope,
        }


def loop_timing(run: RunData) -> tuple[dict[str, dict[str, float]], dict[str, float]]:
    """(per-window statistic -> {median, max, reports}, running totals) from the controller's /diagnostics."""
    records = run.controller_status()
    timing: dict[str, dict[str, float]] = {}
    for key in WINDOW_KEYS:
        values = [v for r in records if (v := r.report.number(key)) is not None and math.isfinite(v)]
        if values:
            timing[key] = {
                "median": float(np.median(values)),
                "max": float(np.max(values)),
                "reports": len(values),
            }
    totals: dict[str, float] = {}
    for key in TOTAL_KEYS:
        for record in reversed(records):
            value = record.report.number(key)
            if value is not None:
                totals[key] = value
                break
    return timing, totals


def time_origin(run: RunData, trace: dict[str, FloatArray]) -> float:
    """The stamp [s] the report's times count from: the trace's own (``t = stamp - origin``, see
    :func:`eh_bag.align.align`: 0 in lockstep, the first command's stamp in real time); without
    commands 0 in lockstep and the controller's first status stamp in real time."""
    if trace["stamp"].size:
        return stamp_origin(run, trace["stamp"])
    statuses = run.controller_status()
    if run_mode(run) == "lockstep" or not statuses:
        return 0.0
    return min(r.stamp for r in statuses)


def watchdog_events(run: RunData, origin: float = 0.0) -> list[dict[str, Any]]:
    """Every change of the controller's reported level: its time ``t_s`` [s] since ``origin`` (the
    run's start, :func:`time_origin`), header stamp ``stamp_s`` [s], level name and message."""
    events: list[dict[str, Any]] = []
    previous: int | None = None
    for record in run.controller_status():
        level = record.report.level
        if level != previous:
            events.append(
                {
                    "t_s": record.stamp - origin,
                    "stamp_s": record.stamp + run.stamp_origin_ns * 1e-9,  # the header stamp, ROS time
                    "level": diag.LEVEL_NAMES.get(level, str(level)),
                    "message": record.report.message,
                }
            )
            previous = level
    return events


def envelope_summary(run: RunData, trace: dict[str, FloatArray]) -> dict[str, Any]:
    """The controller's envelope over the run (:func:`envelope_from` its last envelope status and the
    trace's extremes of x1)."""
    records = run.controller_status()
    last = next(
        (r.report for r in reversed(records) if r.report.number(diag.KEY_LIMIT_TIME_TOTAL) is not None), None
    )
    x1 = trace["x1"][np.isfinite(trace["x1"])] if trace["x1"].size else np.empty(0)
    return envelope_from(last, float(x1.min()) if x1.size else None, float(x1.max()) if x1.size else None)


def envelope_from(last: diag.StatusReport | None, low: float | None, high: float | None) -> dict[str, Any]:
    """The controller's envelope over a run: time in LIMIT and its entries (its last status ``last``),
    the e-stop's engagements and resets, the limits in force, and the closest approach of the piston to
    each end stop and soft limit (from the run's extremes of x1 ``low`` / ``high``, else the
    controller's own running minimum and maximum); empty without an envelope status."""
    if last is None:
        return {}
    lower, upper, soft_lower, soft_upper, _velocity = (last.number(k) for k in diag.ENVELOPE_LIMIT_KEYS)
    low = low if low is not None else last.number(diag.KEY_POSITION_MIN)
    high = high if high is not None else last.number(diag.KEY_POSITION_MAX)
    out: dict[str, Any] = {
        "state": last.values.get(diag.KEY_ENVELOPE, ""),
        "limits_source": last.values.get(diag.KEY_LIMITS_SOURCE, ""),
        "limit_time_s": last.number(diag.KEY_LIMIT_TIME_TOTAL),
        "limit_entries": last.number(diag.KEY_LIMIT_ENTRIES_TOTAL),
        "position_min_m": low,
        "position_max_m": high,
        "speed_max_m_s": last.number(diag.KEY_SPEED_MAX),
        # The e-stop's events over the run (its counters; absent from a controller without one).
        "estop": last.values.get(diag.KEY_ESTOP, ""),
        "estop_engagements": last.number(diag.KEY_ESTOP_ENGAGED_TOTAL),
        "estop_resets": last.number(diag.KEY_ESTOP_RESETS_TOTAL),
    }
    for key, value in zip(
        diag.ENVELOPE_LIMIT_KEYS, (lower, upper, soft_lower, soft_upper, _velocity), strict=True
    ):
        out[key] = value
    if low is not None and high is not None and lower is not None and upper is not None:
        out["lower_stop_clearance_m"] = low - lower
        out["upper_stop_clearance_m"] = upper - high
    return out


def _u_max(run: RunData) -> float:
    text = run.latest_value("u_max")
    try:
        return float(text) if text is not None else math.inf
    except ValueError:
        return math.inf


def _metrics(
    trace: dict[str, FloatArray], run: RunData, t_start: float
) -> tuple[dict[str, float] | None, str]:
    needed = {"r": contract.REFERENCE, "x1": contract.JOINT_STATES}
    if not trace["u"].size:
        return None, f"no tracking metrics: no {contract.SERVOVALVE_COMMAND.resolve(run.namespace)} messages"
    absent = [topic.resolve(run.namespace) for col, topic in needed.items() if np.isnan(trace[col]).all()]
    if absent:
        return None, f"no tracking metrics: {', '.join(absent)} missing"
    valid = ~(np.isnan(trace["r"]) | np.isnan(trace["x1"]))
    try:
        metrics = tracking_metrics(
            trace["t"][valid],
            trace["r"][valid],
            trace["x1"][valid],
            trace["u"][valid],
            control_period(trace["stamp"]),
            u_max=_u_max(run),
            t_start=t_start,
        )
    except ValueError as err:
        return None, f"no tracking metrics: {err}"
    skipped = int(np.count_nonzero(~valid))
    note = f"{skipped} ticks before the first reference/piston sample left out" if skipped else ""
    return metrics, note


def make_report(bag: Path | str, out: Path | None, t_start: float = 2.0, progress: bool = True) -> Report:
    """Compute the report of ``bag`` streaming (:func:`stream_report`: memory flat in the
    bag's length); with ``out``, write figures, ``trace.csv`` and ``report.json`` there."""
    report: Report = stream_report(bag, out, t_start=t_start, progress=progress)
    return report


def make_report_batch(
    bag: Path | str, out: Path | None, t_start: float = 2.0, progress: bool = True
) -> Report:
    """The report of ``bag`` with the whole run in memory (:func:`eh_bag.bagread.load_run`): the
    reference the streaming report is tested and benchmarked against."""
    run = load_run(bag, progress=progress)
    trace = align(run)
    metrics, note = _metrics(trace, run, t_start)
    timing, totals = loop_timing(run)
    report = Report(
        bag=Path(bag),
        mode=run_mode(run),
        controller=run.latest_value("controller"),
        rows=int(trace["t"].size),
        missing=run.missing,
        problems=run.problems,
        rejected=run.rejected,
        metrics=metrics,
        metrics_note=note,
        loop_timing=timing,
        totals=totals,
        watchdog=watchdog_events(run, time_origin(run, trace)),
        envelope=envelope_summary(run, trace),
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        csv_path = out / "trace.csv"
        table = np.column_stack([trace[name] for name in CSV_COLUMNS]) if report.rows else np.empty((0, 12))
        np.savetxt(csv_path, table, fmt="%.12g", delimiter=",", header=",".join(CSV_COLUMNS), comments="")
        from eh_bag.figures import write_figures  # noqa: PLC0415 - matplotlib only when figures are written

        report.files = [csv_path, *write_figures(trace, out, f"{Path(bag).name} ({report.mode})")]
        json_path = out / "report.json"
        json_path.write_text(json.dumps(report.document(), indent=2) + "\n", encoding="utf-8")
        report.files.append(json_path)
    return report


def _seconds(value: float) -> str:
    return f"{value * 1e3:.3f} ms" if abs(value) < 1.0 else f"{value:.3f} s"


def format_report(report: Report) -> str:
    """The report as text for the terminal."""
    lines = [f"bag: {report.bag}  mode: {report.mode}  controller: {report.controller or 'unknown'}"]
    lines.append(f"ticks (distinct commands): {report.rows}")
    if report.missing:
        lines.append(f"missing topics: {', '.join(report.missing)}")
    lines.extend(f"problem: {p}" for p in report.problems)
    for topic, reasons in report.rejected.items():
        lines.append(f"rejected on {topic}: " + ", ".join(f"{n} {reason}" for reason, n in reasons.items()))
    if report.metrics is not None:
        m = report.metrics
        lines.append(
            f"tracking (t >= {m['t_start']:g} s, {int(m['samples'])} samples): "
            f"rms error {m['rms_error_m'] * 1e3:.4f} mm, max error {m['max_error_m'] * 1e3:.4f} mm, "
            f"u_peak {m['u_peak']:.4g}, saturated {m['saturated_fraction'] * 100:.2f} %, "
            f"control variation {m['control_variation']:.4g} 1/s"
        )
    if report.metrics_note:
        lines.append(report.metrics_note)
    if report.loop_timing:
        lines.append("loop timing from /diagnostics (median / worst report window):")
        for key, stats in report.loop_timing.items():
            if key == diag.KEY_MISSED:
                lines.append(f"  {key}: {stats['median']:g} / {stats['max']:g}")
            else:
                lines.append(f"  {key}: {_seconds(stats['median'])} / {_seconds(stats['max'])}")
    else:
        lines.append("loop timing: no controller status on /diagnostics")
    if report.totals:
        lines.append("totals: " + ", ".join(f"{k} {v:g}" for k, v in report.totals.items()))
    if report.watchdog:
        lines.append("watchdog (controller level changes):")
        lines.extend(f"  t={e['t_s']:.3f} s {e['level']}: {e['message']}" for e in report.watchdog)
    env = report.envelope
    if env:
        lines.append(
            f"envelope ({env['state']}, limits from {env['limits_source']}): "
            f"time in LIMIT {env['limit_time_s']:.3f} s, {env['limit_entries']:g} entries, "
            f"peak speed {env['speed_max_m_s']:.3f} m/s"
        )
        if "lower_stop_clearance_m" in env:
            lines.append(
                f"  closest approach: lower stop {env['lower_stop_clearance_m'] * 1e3:.2f} mm "
                f"(x1 min {env['position_min_m'] * 1e3:.2f} mm, soft {env['soft_lower_m'] * 1e3:g}, "
                f"stop {env['limit_lower_m'] * 1e3:g}), "
                f"upper stop {env['upper_stop_clearance_m'] * 1e3:.2f} mm "
                f"(x1 max {env['position_max_m'] * 1e3:.2f} mm, soft {env['soft_upper_m'] * 1e3:g}, "
                f"stop {env['limit_upper_m'] * 1e3:g})"
            )
        if env.get("estop_engagements") is not None:
            lines.append(
                f"e-stop ({env['estop'] or 'unknown'} at the end): {env['estop_engagements']:g} "
                f"engagements, {env['estop_resets'] or 0:g} resets"
            )
    for path in report.files:
        lines.append(f"wrote {path}")
    return "\n".join(lines)


# --- eh-bag report, streaming ---------------------------------------------------------------------------


def stream_report(
    bag: Path | str,
    out: Path | None,
    t_start: float = 2.0,
    progress: bool = True,
    consumers: tuple[Callable[[dict[str, FloatArray]], None], ...] = (),
    run: StreamRun | None = None,
) -> Any:
    """``eh-bag report`` in one pass over ``bag`` (:class:`eh_bag.report.Report`); with ``out`` the
    trace.csv (every tick, written chunk by chunk), the figures (of at most :data:`FIGURE_POINTS`
    ticks) and report.json. ``consumers`` get every chunk too (the season's identification)."""

    folder = Path(bag)
    run = run if run is not None else StreamRun(folder)
    statuses = DiagnosticsAccumulator(WINDOW_KEYS, TOTAL_KEYS)
    metrics_acc: MetricsAccumulator | None = None
    decimator: Decimator | None = None
    csv = None
    low: float | None = None  # the piston's extremes over the run (the envelope's closest approaches)
    high: float | None = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        csv = (out / "trace.csv").open("w", encoding="utf-8")
        csv.write(",".join(CSV_COLUMNS) + "\n")
    try:
        for chunk in iter_rows(folder, run, progress=progress, on_status=statuses):
            if metrics_acc is None:
                metrics_acc = MetricsAccumulator(t_start, run.u_max)
                expected = run.topic_counts.get(contract.SERVOVALVE_COMMAND.resolve(run.namespace), 0)
                decimator = Decimator(expected)
            metrics_acc.add(chunk)
            x1 = chunk["x1"][np.isfinite(chunk["x1"])]
            if x1.size:
                low = min(low, float(x1.min())) if low is not None else float(x1.min())
                high = max(high, float(x1.max())) if high is not None else float(x1.max())
            if decimator is not None and out is not None:
                decimator.add(chunk)
            if csv is not None:
                np.savetxt(
                    csv, np.column_stack([chunk[name] for name in CSV_COLUMNS]), fmt="%.12g", delimiter=","
                )
            for consume in consumers:
                consume(chunk)
    finally:
        if csv is not None:
            csv.close()
    metrics: dict[str, float] | None = None
    note = ""
    command = contract.SERVOVALVE_COMMAND.resolve(run.namespace)
    if metrics_acc is None:
        note = f"no tracking metrics: no {command} messages"
    else:
        absent = [
            t.resolve(run.namespace)
            for t in (contract.REFERENCE, contract.JOINT_STATES)
            if t.resolve(run.namespace) in run.missing
        ]
        if absent:
            note = f"no tracking metrics: {', '.join(absent)} missing"
        else:
            try:
                metrics = metrics_acc.result(control_period_of(metrics_acc.stamps_head))
            except ValueError as err:
                note = f"no tracking metrics: {err}"
            if metrics_acc.skipped:
                note = (
                    note or f"{metrics_acc.skipped} ticks before the first reference/piston sample left out"
                )
    if run.rows == 0 and run.mode != "lockstep" and statuses.first_stamp is not None:
        run.t_origin = statuses.first_stamp
    watchdog = [
        {
            "t_s": stamp - run.t_origin,
            "stamp_s": stamp + run.stamp_origin_ns * 1e-9,
            "level": diag.LEVEL_NAMES.get(level, str(level)),
            "message": message,
        }
        for stamp, level, message in statuses.events
    ]
    report = Report(
        bag=folder,
        mode=statuses.latest.get(diag.KEY_MODE) or run.mode,
        controller=statuses.latest.get("controller"),
        rows=run.rows,
        missing=run.missing,
        problems=run.problems,
        rejected=run.rejected,
        metrics=metrics,
        metrics_note=note,
        loop_timing=statuses.timing(),
        totals=statuses.totals,
        watchdog=watchdog,
        envelope=envelope_from(statuses.last_envelope, low, high),
    )
    run.watchdog_counts = statuses.watchdog_counts()
    if out is not None:
        from eh_bag.figures import write_figures  # noqa: PLC0415 (matplotlib: only with figures)

        trace = (
            decimator.trace() if decimator is not None else {n: np.empty(0) for n in ("stamp", *CSV_COLUMNS)}
        )
        report.files = [out / "trace.csv", *write_figures(trace, out, f"{folder.name} ({report.mode})")]
        json_path = out / "report.json"
        json_path.write_text(json.dumps(report.document(), indent=2) + "\n", encoding="utf-8")
        report.files.append(json_path)
    return report
