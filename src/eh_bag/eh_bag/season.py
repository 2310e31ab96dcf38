"""``eh-bag season``: the health of each rig across its runs, one Dask task per bag.

1. Every bag under the paths given (a folder with ``metadata.yaml``, or MCAP parts without one: an
   unreadable bag is a row with its error) is filed by the recorder's custom data
   (:mod:`eh_bag.fleet`: ``rig_id``, ``start_wall_ns``), each rig's runs in wall-clock order (the
   folder name breaks ties).
2. Each bag not yet in ``DIR/runs.parquet`` is one task (:func:`analyse_bag`) on a Dask cluster:
   a local one of this machine's cores (one thread per worker: the fits are numpy/scipy on one core)
   or ``--scheduler tcp://HOST:PORT``. The task streams the bag once (:mod:`eh_bag.stream`): tracking
   metrics, watchdog and rejection counts, and the plant's parameters identified over bounded
   windows, each with its standard error. A task that fails is a row with its error.
3. Change detection per rig and health parameter (:func:`detect_changes`), ``alarms.json`` and
   ``report.md`` with a trend figure per parameter.

Change detection: a two-sided CUSUM of robust z-scores against the rig's own baseline, and a
step test beside it (docs/season.md says why).

- Baseline: the first :data:`BASELINE_RUNS` runs of the rig that excite the parameter (and whose fit
  is trusted); self-starting after it: each later run is scored against all the usable runs before
  it (a run beyond :data:`STEP_EACH_Z` joins them one run late: a step's second run is scored
  without its first). Centre: their median m. Scale: each run's own standard error se_i (floored at
  :data:`RELATIVE_FLOOR` of |m|), times those runs' robust Birge ratio R = max(1, 1.4826
  median_b(|v_b - m| / se_b)) (the median run's own zero residual left out): R is 1 when the stderrs
  explain the run-to-run scatter, more when loads, sensors, excitation add to it; in quadrature the
  centre's own uncertainty 1.2533 R median(se_b) / sqrt(n): sigma_i = sqrt((R se_i)^2 + se_m^2).
- z_i = clip((v_i - m) / sigma_i, -Z_CLIP, Z_CLIP): the clip (a Huber-type bound) caps what one
  bad fit adds, so one outlier never alarms on its own.
- S+_i = max(0, S+_{i-1} + z_i - K), S-_i likewise: an alarm when either exceeds H (K = 1, H = 5:
  two runs beyond 4 sigma alarm at the second; a drift once its z-scores' excess over 1 sums to 5).
- The step test: two usable runs in a row, each beyond :data:`STEP_EACH_Z` the same way, whose
  combined z (z_1 + z_2) / sqrt(2) exceeds :data:`STEP_Z` (a 4-sigma mean of the two; each beyond 2 so
  that one outlier beside an ordinary run is no step): a step whose runs are 3-4 sigma each alarms at
  its second run, where the CUSUM needed more.
- The first-order valve (Ka, tau) is left out of a run whose second-order valve (an, bn, cn) is
  trusted: that valve is then watched through those (a first-order fit of a second-order valve moves
  with the operating point).
- Onset: of the step test's two runs the one beyond ONSET_Z (both: the one the value jumped
  into); for the CUSUM, the first run after its last zero before the
  alarm (the classic CUSUM change-point estimate) whose z-score exceeds :data:`ONSET_Z` in the
  alarm's direction. Kind: ``step`` when the jump into the onset run is more than twice the change
  over the runs after it up to the alarm, else ``drift``. ``change``: the alarm run's value over m,
  minus 1.

Why CUSUM over EWMA or a change-point test: it is the optimal detector (Lorden) of a persistent
shift against a known baseline, needs one pass and O(1) state per parameter (a season grows a run at
a time), and its onset estimate comes with it; run on clipped robust z-scores it keeps these
properties for heavy-tailed scatter. The load (``load_*``) differs from branch to branch: reported,
never alarmed.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.storage import BagError, read_metadata

HEALTH_PARAMETERS = (
    "m",
    "ks",
    "bd",
    "alpha",
    "beta",
    "gamma",
    "Ka",
    "tau",
    "an",
    "bn",
    "cn",
    "static_friction",
    "coulomb_friction",
    "stribeck_velocity",
)
"""The rig's parameters (``eh-bag identify``'s names): change detection runs on these."""
LOAD_PARAMETERS = ("load_offset", "load_amplitude", "load_frequency", "load_phase")
"""The branch's load M(t): reported per run, never alarmed."""
PARAMETERS = HEALTH_PARAMETERS + LOAD_PARAMETERS
METRICS = ("rms_error_m", "max_error_m", "u_peak", "saturated_fraction", "control_variation")
COUNTS = (
    "watchdog_warn",
    "watchdog_error",
    "faults_total",
    "safe_ticks_total",
    "missed_total",
    "rejected_total",
    "rejected_messages",
)

BASELINE_RUNS = 5
"""Runs of the rig (that excite the parameter) forming its baseline."""
RELATIVE_FLOOR = 0.005
"""Smallest scale of the z-scores, as a share of the baseline's centre."""
Z_CLIP = 4.0
CUSUM_K = 1.0
CUSUM_H = 5.0
STEP_Z = 4.0
"""The step test: two runs in a row whose mean z-score (z_1 + z_2) / sqrt(2) exceeds this..."""
STEP_EACH_Z = 2.0
"""... and each beyond this, the same way (one outlier is no step)."""
ONSET_Z = 3.0
"""|z| from which a run counts as changed when the onset is placed (0.3 % of ordinary scatter)."""
MAD_TO_SIGMA = 1.4826
MEDIAN_EFFICIENCY = 1.2533
"""sqrt(pi / 2): the standard error of a normal sample's median over that of its mean."""


@dataclass(frozen=True)
class BagEntry:
    """A bag found on disk, filed (rig, start) from its metadata before it is analysed."""

    path: Path
    rig_id: str
    start_ns: int
    """Wall-clock start [ns since the epoch]; the bag's own start when the recorder wrote none; -1 unknown."""

    @property
    def key(self) -> tuple[str, int, str]:
        return (self.rig_id, self.start_ns, self.path.name)


def find_bags(paths: Sequence[Path]) -> list[Path]:
    """Every bag folder under ``paths``: a folder with metadata.yaml or with .mcap parts."""
    found: set[Path] = set()
    for path in paths:
        if not path.exists():
            raise BagError(f"{path}: no such bag or folder")
        if (path / "metadata.yaml").is_file() or any(path.glob("*.mcap")):
            found.add(path.resolve())
            continue
        for meta in path.rglob("metadata.yaml"):
            found.add(meta.parent.resolve())
        for part in path.rglob("*.mcap"):
            found.add(part.parent.resolve())
    return sorted(found)


def file_bag(path: Path) -> BagEntry:
    """Rig and wall-clock start from the recorder's custom data (rig ``unknown``, start -1 if none)."""
    try:
        meta = read_metadata(path)
    except BagError:
        return BagEntry(path, "unknown", -1)
    custom = meta.get("custom_data") or {}
    try:
        start = int(custom.get("start_wall_ns") or meta["starting_time"]["nanoseconds_since_epoch"])
    except (KeyError, TypeError, ValueError):
        start = -1
    return BagEntry(path, str(custom.get("rig_id") or "unknown"), start)


def order_bags(entries: Sequence[BagEntry]) -> list[BagEntry]:
    """Grouped by rig, each rig's runs by wall-clock start, the folder name as the tie-break."""
    return sorted(entries, key=lambda e: e.key)


# --- one task: one bag -----------------------------------------------------------------------------------


def analyse_bag(path: str, base_path: str | None = None, t_start: float = 2.0) -> dict[str, Any]:
    """The row of one bag (a Dask task): metrics, counts, each parameter with ``<name>_stderr`` and
    ``<name>_excited``, ``<name>_trusted``; ``error`` names what failed (the rest of the row stays what
    could be had)."""
    from eh_bag.identify import CI_SIGMAS, load_base  # noqa: PLC0415
    from eh_bag.identify.windows import WindowedIdentification  # noqa: PLC0415
    from eh_bag.report import stream_report  # noqa: PLC0415
    from eh_bag.stream import StreamRun  # noqa: PLC0415

    began = time.perf_counter()
    entry = file_bag(Path(path))
    row: dict[str, Any] = {
        "bag": str(path),
        "rig_id": entry.rig_id,
        "start_ns": entry.start_ns,
        "error": "",
        "identify_note": "",
    }
    try:
        meta = read_metadata(Path(path))
        custom = meta.get("custom_data") or {}
        row["namespace"] = str(custom.get("namespace", ""))
        row["config_hash"] = str(custom.get("config_hash", ""))
        row["software_version"] = str(custom.get("software_version", ""))
        base = load_base(base_path)
        run = StreamRun(Path(path))
        windows = WindowedIdentification(base, lambda: run.mode)
        report = stream_report(path, None, t_start=t_start, progress=False, consumers=(windows.add,), run=run)
        windows.finish()
        row["mode"] = report.mode
        row["ticks"] = report.rows
        row["duration_s"] = report.rows * 1e-3
        for name in METRICS:
            row[name] = float(report.metrics[name]) if report.metrics else math.nan
        counts = {**run.watchdog_counts, **report.totals}
        counts["rejected_messages"] = sum(sum(r.values()) for r in report.rejected.values())
        for name in COUNTS:
            row[name] = float(counts.get(name, math.nan))
        try:
            found = windows.pooled()
        except BagError as err:
            row["identify_note"] = str(err)
            found = None
        if found is not None:
            row["identify_windows"] = len(windows.windows)
            row["identify_note"] = "; ".join(found.warnings)
            for name in PARAMETERS:
                estimate = found.estimates.get(name)
                if estimate is None:
                    continue
                row[name] = float(estimate.value)
                row[f"{name}_stderr"] = float(estimate.ci / CI_SIGMAS)
                row[f"{name}_excited"] = bool(estimate.excited)
                # A poor fit or one that ended on a bound is no measurement of the rig (eh-bag identify's
                # flags): such a run is left out of the change detection like an unexcited one.
                row[f"{name}_trusted"] = bool(estimate.trusted)
    except BagError as err:
        row["error"] = str(err)
    except Exception as err:
        row["error"] = f"{type(err).__name__}: {' '.join(str(err).split())}"
    row["analysis_s"] = time.perf_counter() - began
    return row


# --- change detection ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Alarm:
    rig_id: str
    parameter: str
    kind: str
    first_bag: str
    change: float
    onset_index: int
    alarm_index: int

    def document(self) -> dict[str, Any]:
        return {
            "rig_id": self.rig_id,
            "parameter": self.parameter,
            "kind": self.kind,
            "first_bag": self.first_bag,
            "change": self.change,
            "alarm_bag_index": self.alarm_index,
        }


def _scale(v: np.ndarray, s: np.ndarray, pool: Sequence[int]) -> tuple[float, float, float, float]:
    """(centre m, Birge ratio R, the centre's standard error, the stderr floor) of the runs ``pool``."""
    centre = float(np.median(v[pool]))
    floor = RELATIVE_FLOOR * abs(centre)
    se_pool = np.maximum(np.where(np.isfinite(s[pool]), s[pool], 0.0), floor)
    # The pool's scatter in units of each run's own standard error (a robust Birge ratio): 1 when the
    # stderrs explain the run-to-run scatter, more when loads, sensors, excitation add to it. With an
    # odd pool the median run's own residual is 0 by construction: left out (it biased the ratio low
    # by a quarter with 5 runs, and with it the z-scores high).
    residual = np.abs(v[pool] - centre) / se_pool
    residual = np.delete(residual, int(np.argmin(residual))) if len(pool) % 2 else residual
    ratio = max(1.0, MAD_TO_SIGMA * float(np.median(residual))) if residual.size else 1.0
    # The centre's own uncertainty: the median of n runs, 1.2533 sigma / sqrt(n), sigma a pooled
    # run's scaled stderr (the same scale as the z-scores').
    centre_se = MEDIAN_EFFICIENCY * ratio * float(np.median(se_pool)) / math.sqrt(len(pool))
    return centre, ratio, centre_se, floor


def cusum_alarm(
    values: Sequence[float], stderrs: Sequence[float], baseline: int = BASELINE_RUNS
) -> tuple[int, int, str, float] | None:
    """(onset index, alarm index, kind, relative change) of the first change in ``values`` (runs in
    order, NaN where not excited or not trusted), or None. See the module's docstring for the method."""
    v = np.asarray(values, dtype=float)
    s = np.asarray(stderrs, dtype=float)
    usable = np.flatnonzero(np.isfinite(v))
    if usable.size <= baseline:
        return None
    pool = [int(j) for j in usable[:baseline]]
    up = down = 0.0
    last_zero_up = last_zero_down = pool[-1] if pool else -1
    zs: dict[int, float] = {}
    previous_z = 0.0
    centre = math.nan
    pending: int | None = None
    for i in (int(j) for j in usable[baseline:]):
        # Self-starting: each run is scored against every usable run before it (the baseline's first).
        centre, ratio, centre_se, floor = _scale(v, s, pool)
        se = float(s[i]) if math.isfinite(s[i]) else 0.0
        sigma = max(math.hypot(ratio * max(se, floor), centre_se), 1e-300)
        z = float(np.clip((v[i] - centre) / sigma, -Z_CLIP, Z_CLIP))
        zs[i] = z
        up = max(0.0, up + z - CUSUM_K)
        down = max(0.0, down - z - CUSUM_K)
        if up == 0.0:
            last_zero_up = i
        if down == 0.0:
            last_zero_down = i
        # The step test beside the CUSUM: two runs in a row each beyond STEP_EACH_Z the same way,
        # their combined z beyond STEP_Z.
        step = (
            min(abs(z), abs(previous_z)) > STEP_EACH_Z
            and z * previous_z > 0.0
            and abs(z + previous_z) / math.sqrt(2.0) > STEP_Z
        )
        previous_z = z
        if step or up > CUSUM_H or down > CUSUM_H:
            positive = z > 0.0 if step else up > CUSUM_H
            sign = 1.0 if positive else -1.0
            after_zero = last_zero_up if sign > 0.0 else last_zero_down
            # A CUSUM's onset is the first run past its last zero that stands out (|z| > ONSET_Z, in
            # the alarm's direction): a run of ordinary scatter just before the change does not move it.
            if step:
                # Of the step's two runs, the one that stands out (sign z > ONSET_Z); when both do,
                # the one the value jumped into (a run of high scatter just before a step is not its
                # onset); when neither, the first.
                first, second = [int(j) for j in usable if j <= i][-2:]
                out = [j for j in (first, second) if sign * zs[j] > ONSET_Z]
                before_first = usable[usable < first]
                into_first = v[first] - (float(v[before_first[-1]]) if before_first.size else centre)
                if len(out) == 2:
                    onset = second if sign * (v[second] - v[first]) > sign * into_first else first
                else:
                    onset = out[0] if out else first
            else:
                later = [int(j) for j in usable if after_zero < j <= i]
                onset = next((j for j in later if sign * zs[j] > ONSET_Z), later[0])
            before = usable[usable < onset]
            prior = float(v[before[-1]]) if before.size else centre
            jump = abs(v[onset] - prior)
            rest = abs(v[i] - v[onset])
            kind = "step" if jump > 2.0 * rest else "drift"
            change = float(v[i] / centre - 1.0) if centre else math.inf
            return onset, i, kind, change
        # A run beyond STEP_EACH_Z joins the pool one run late: the next run is scored without it,
        # so that the two runs of a step are both scored against the runs before the step.
        if pending is not None:
            pool.append(pending)
        pending = None
        if abs(z) > STEP_EACH_Z:
            pending = i
        else:
            pool.append(i)
    return None


def detect_changes(rows: Sequence[dict[str, Any]], baseline: int = BASELINE_RUNS) -> list[Alarm]:
    """Alarms per rig and health parameter over ``rows`` (ordered by rig, start, folder name)."""
    alarms: list[Alarm] = []
    by_rig: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        by_rig.setdefault(str(row.get("rig_id")), []).append(row)
    for rig, all_runs in by_rig.items():
        runs = [r for r in all_runs if not r.get("error")]
        for name in HEALTH_PARAMETERS:
            values = [_health_value(r, name) for r in runs]
            stderrs = [_number(r.get(f"{name}_stderr")) for r in runs]
            found = cusum_alarm(values, stderrs, baseline)
            if found is not None:
                onset, at, kind, change = found
                alarms.append(Alarm(rig, name, kind, str(runs[onset]["bag"]), change, onset, at))
    return alarms


def _number(value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return math.nan
    return out


def _value(row: dict[str, Any], name: str) -> float:
    """The run's estimate of ``name``, NaN when it did not excite it or its fit is not trusted."""
    if not row.get(f"{name}_excited") or not row.get(f"{name}_trusted", True):
        return math.nan
    return _number(row.get(name))


FIRST_ORDER_VALVE = ("Ka", "tau")
SECOND_ORDER_VALVE = ("an", "bn", "cn")


def _health_value(row: dict[str, Any], name: str) -> float:
    """The run's estimate of ``name`` for the change detection: :func:`_value`, but the first-order
    valve (Ka, tau) left out of a run whose second-order valve (an, bn, cn) is trusted: the valve is
    then watched through those, and a first-order fit of a second-order valve moves with the operating
    point (measured: tau -20 % while the flow gain gamma fell 50 %, an, bn, cn within 1.5 %)."""
    if name in FIRST_ORDER_VALVE and all(math.isfinite(_value(row, n)) for n in SECOND_ORDER_VALVE):
        return math.nan
    return _value(row, name)


# --- the table, the report --------------------------------------------------------------------------------


def read_runs(path: Path) -> list[dict[str, Any]]:
    """The rows of runs.parquet (none when it does not exist yet)."""
    if not path.exists():
        return []
    import pyarrow.parquet as pq  # noqa: PLC0415

    rows: list[dict[str, Any]] = pq.read_table(path).to_pylist()
    return rows


def write_runs(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """runs.parquet with one row per bag (``start`` a UTC timestamp [us]), atomically replaced."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    front = ["bag", "rig_id", "start", "start_ns", "error"]
    order = [c for c in front if c in columns or c == "start"] + [c for c in columns if c not in front]
    data: dict[str, list[Any]] = {c: [] for c in order}
    for row in rows:
        for c in order:
            if c == "start":
                ns = row.get("start_ns", -1)
                data[c].append(None if ns is None or ns < 0 else int(ns) // 1000)
            else:
                data[c].append(row.get(c))
    arrays = {}
    for c, values in data.items():
        if c == "start":
            arrays[c] = pa.array(values, type=pa.timestamp("us", tz="UTC"))  # start_ns keeps the ns
        else:
            arrays[c] = pa.array(values)
    table = pa.table(arrays)
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)


def _ordered(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return sorted(
        rows, key=lambda r: (str(r.get("rig_id")), int(r.get("start_ns") or -1), Path(str(r["bag"])).name)
    )


def write_report(out: Path, rows: Sequence[dict[str, Any]], alarms: Sequence[Alarm]) -> list[Path]:
    """report.md with the runs, the failed bags, the alarms and a trend figure per parameter and rig."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    lines = ["# Season report (`eh-bag season`)", ""]
    failed = [r for r in rows if r.get("error")]
    rigs = sorted({str(r.get("rig_id")) for r in rows})
    lines.append(f"{len(rows)} bags, {len(rigs)} rigs ({', '.join(rigs)}), {len(failed)} not analysed.")
    lines += ["", "## Alarms", ""]
    if alarms:
        lines += ["| rig | parameter | kind | first bag | change |", "|---|---|---|---|---|"]
        for a in alarms:
            lines.append(f"| {a.rig_id} | {a.parameter} | {a.kind} | `{a.first_bag}` | {a.change:+.3f} |")
    else:
        lines.append("none")
    if failed:
        lines += ["", "## Bags not analysed", ""]
        lines += [f"- `{r['bag']}`: {r['error']}" for r in failed]
    written: list[Path] = []
    for rig in rigs:
        runs = [r for r in rows if str(r.get("rig_id")) == rig and not r.get("error")]
        lines += [
            "",
            f"## Rig {rig}",
            "",
            "| run | bag | rms error [mm] | watchdog warn/error |",
            "|---|---|---|---|",
        ]
        for i, r in enumerate(runs):
            rms = _number(r.get("rms_error_m")) * 1e3
            lines.append(
                f"| {i} | `{Path(str(r['bag'])).name}` | {rms:.4f} | "
                f"{_number(r.get('watchdog_warn')):g}/{_number(r.get('watchdog_error')):g} |"
            )
        for name in PARAMETERS:
            values = np.asarray([_value(r, name) for r in runs], dtype=float)
            if not runs or not np.isfinite(values).any():
                lines.append(f"\n{name}: not excited by any run of this rig")
                continue
            errors = np.asarray([_number(r.get(f"{name}_stderr")) for r in runs], dtype=float)
            fig, ax = plt.subplots(figsize=(7.0, 3.0))
            index = np.arange(len(runs))
            ax.errorbar(
                index, values, yerr=np.where(np.isfinite(values), errors, np.nan), fmt="o", ms=3, capsize=2
            )
            for a in alarms:
                if a.rig_id == rig and a.parameter == name:
                    ax.axvline(a.onset_index, color="tab:red", ls="--", label=f"{a.kind} onset")
                    ax.legend(loc="best")
            role = "load: reported, not alarmed" if name in LOAD_PARAMETERS else "health"
            ax.set(xlabel="run (wall-clock order)", ylabel=name, title=f"{rig}: {name} ({role})")
            ax.grid(alpha=0.3)
            fig.tight_layout()
            path = figures / f"{_safe(rig)}_{name}.png"
            fig.savefig(path, dpi=90)
            plt.close(fig)
            written.append(path)
            lines.append(f"\n![{rig} {name}](figures/{path.name})")
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [report, *written]


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text)


# --- the command -------------------------------------------------------------------------------------------


def run_season(
    paths: Sequence[Path],
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    base_path: Path | None = None,
    baseline: int = BASELINE_RUNS,
    log: Any = None,
) -> dict[str, Any]:
    """``eh-bag season``: analyse the bags not in ``out/runs.parquet`` yet, then detect and report."""
    log = log or sys.stderr
    out.mkdir(parents=True, exist_ok=True)
    table = out / "runs.parquet"
    known = read_runs(table)
    seen = {str(r["bag"]) for r in known}
    entries = order_bags([file_bag(p) for p in find_bags(paths)])
    new = [e for e in entries if str(e.path) not in seen]
    print(f"eh-bag season: {len(entries)} bags found, {len(new)} new, {len(known)} in {table}", file=log)
    rows = list(known)
    if new:
        rows += _analyse(new, scheduler, workers, None if base_path is None else str(base_path), log)
    rows = _ordered(rows)
    write_runs(table, rows)
    alarms = detect_changes(rows, baseline)
    alarms_path = out / "alarms.json"
    alarms_path.write_text(
        json.dumps({"alarms": [a.document() for a in alarms]}, indent=2) + "\n", encoding="utf-8"
    )
    files = write_report(out, rows, alarms)
    return {
        "rows": len(rows),
        "new": len(new),
        "alarms": [a.document() for a in alarms],
        "files": [table, alarms_path, *files],
    }


def _analyse(
    entries: Sequence[BagEntry], scheduler: str | None, workers: int | None, base: str | None, log: Any
) -> list[dict[str, Any]]:
    from distributed import Client, LocalCluster, as_completed  # noqa: PLC0415

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout=30)
    else:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = Client(cluster)
    rows: list[dict[str, Any]] = []
    try:
        futures = {client.submit(analyse_bag, str(e.path), base, pure=False): e for e in entries}
        for done, future in enumerate(as_completed(futures), start=1):
            entry = futures[future]
            try:
                row = future.result()
            except Exception as err:
                row = {"bag": str(entry.path), "rig_id": entry.rig_id, "start_ns": entry.start_ns}
                row["error"] = f"task failed: {type(err).__name__}: {' '.join(str(err).split())}"
            status = (
                f"error: {row['error']}" if row.get("error") else f"ok ({row.get('analysis_s', 0.0):.1f} s)"
            )
            print(f"[{done}/{len(entries)}] {entry.path}: {status}", file=log, flush=True)
            rows.append(row)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows


def format_season(result: dict[str, Any]) -> str:
    """The season's outcome as text."""
    lines = [f"runs: {result['rows']} ({result['new']} new)"]
    for a in result["alarms"]:
        lines.append(
            f"alarm: {a['rig_id']} {a['parameter']} {a['kind']} {a['change']:+.3f} from {a['first_bag']}"
        )
    if not result["alarms"]:
        lines.append("no alarm")
    lines += [f"wrote {p}" for p in result["files"][:3]]
    return "\n".join(lines)
