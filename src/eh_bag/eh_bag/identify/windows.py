"""Identification of a bag read by the stream (:mod:`eh_bag.stream`): memory flat in the bag's length.

- :class:`WindowedIdentification`: the run cut into windows of :data:`eh_bag.stream.IDENTIFY_WINDOW_S`
  on the tick grid, each identified by :func:`eh_bag.identify.core.identify_arrays` (its fits
  unchanged) as it fills; only one window is held;
- :func:`pool_estimates`: the windows' estimates pooled by inverse variance;
- :func:`run_arrays`: a whole run's identification columns, read by the stream.

The stream knows nothing of identification; this module is the one place where they meet.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.align import control_period
from eh_bag.bagread import FloatArray
from eh_bag.identify.core import identify_arrays
from eh_bag.identify.lsq import CI_SIGMAS
from eh_bag.identify.signals import VELOCITY_WINDOW, velocity_from_position
from eh_bag.identify.types import Estimate, Identification, RunArrays
from eh_bag.storage import BagError
from eh_bag.stream import IDENTIFY_WINDOW_S, StreamRun, iter_rows
from eh_msgs_py import topics as contract

# --- windows of the stream ----------------------------------------------------------------

_ID_COLUMNS = (
    "stamp",
    "x1",
    "x2",
    "x3",
    "x4",
    "u",
    "exact_joint_states",
    "exact_load_pressure",
    "exact_spool",
)


@dataclass
class WindowResult:
    """One window's identification (``error`` set when it could not be identified)."""

    start_s: float
    duration_s: float
    result: Any = None
    error: str = ""


class WindowedIdentification:
    """The run cut into windows of ``window_s`` on the tick grid, each identified by
    :func:`eh_bag.identify.identify_arrays` as it fills (only one window is held)."""

    def __init__(
        self, base: dict[str, Any], mode: Callable[[], str], window_s: float = IDENTIFY_WINDOW_S
    ) -> None:
        self.base = base
        self.mode = mode
        self.window_s = window_s
        self.parts: dict[str, list[FloatArray]] = {name: [] for name in _ID_COLUMNS}
        self.held = 0.0
        self.windows: list[WindowResult] = []
        self.period: float | None = None

    def add(self, chunk: dict[str, FloatArray]) -> None:
        """Take one chunk; fit a window once 1.5 windows are held (so the tail is never short)."""
        if not chunk["stamp"].size:
            return
        if self.period is None and chunk["stamp"].size > 1:
            self.period = float(np.median(np.diff(chunk["stamp"])))
        for name in _ID_COLUMNS:
            self.parts[name].append(chunk[name])
        self.held += chunk["stamp"].size * (self.period or contract.CONTROL_PERIOD_S)
        while self.held >= 1.5 * self.window_s:
            self._fit(self.window_s)

    def finish(self) -> None:
        """Fit what is left (a window of up to 1.5 windows' length)."""
        if self.held > 0.0:
            self._fit(math.inf)

    def _fit(self, length_s: float) -> None:
        columns = {name: np.concatenate(parts) for name, parts in self.parts.items()}
        period = self.period or contract.CONTROL_PERIOD_S
        stamps = columns["stamp"]
        cut = (
            stamps.size if not math.isfinite(length_s) else int(np.searchsorted(stamps, stamps[0] + length_s))
        )
        cut = max(cut, 1)
        window = {name: values[:cut] for name, values in columns.items()}
        for name in _ID_COLUMNS:
            self.parts[name] = [columns[name][cut:]] if cut < stamps.size else []
        self.held = (stamps.size - cut) * period
        start = float(window["stamp"][0])
        duration = float(window["stamp"][-1] - start) + period
        try:
            data = self._arrays(window, period)

            self.windows.append(WindowResult(start, duration, identify_arrays(data, self.base)))
        except BagError as err:
            self.windows.append(WindowResult(start, duration, error=str(err)))
        except (np.linalg.LinAlgError, ValueError) as err:
            self.windows.append(
                WindowResult(start, duration, error=f"the fit failed ({' '.join(str(err).split())})")
            )

    def _arrays(self, window: dict[str, FloatArray], period: float) -> Any:
        """The window as :class:`eh_bag.identify.RunArrays`, as :func:`eh_bag.identify.arrays_from_bag`
        builds them: an even grid of ticks, a gap a NaN row, in lockstep only exact samples."""

        stamps = window["stamp"]
        grid = np.round((stamps - stamps[0]) / period).astype(np.int64)
        n = int(grid[-1]) + 1
        t = stamps[0] + period * np.arange(n)
        columns = {name: np.full(n, math.nan) for name in ("x1", "x2", "x3", "x4", "u")}
        columns["u"][grid] = window["u"]
        exact = self.mode() == "lockstep"
        for names, flag in (
            (("x1", "x2"), "exact_joint_states"),
            (("x3",), "exact_load_pressure"),
            (("x4",), "exact_spool"),
        ):
            found = window[flag] > 0.5 if exact else np.ones(stamps.size, dtype=bool)
            for name in names:
                columns[name][grid[found]] = window[name][found]
        derived = not np.isfinite(columns["x2"]).any()
        if derived and n > VELOCITY_WINDOW:
            columns["x2"] = velocity_from_position(columns["x1"], period)
        return RunArrays(t, columns["x1"], columns["x2"], columns["x3"], columns["x4"], columns["u"], derived)

    def pooled(self) -> Any:
        """The windows' identifications pooled (:func:`pool_estimates`); BagError when none worked."""
        good = [w for w in self.windows if w.result is not None]
        if not good:
            reasons = "; ".join(sorted({w.error for w in self.windows})) or "no command ticks"
            raise BagError(f"cannot identify: {reasons}")
        return pool_estimates([w.result for w in good], failed=[w for w in self.windows if w.result is None])


def pool_estimates(results: list[Any], failed: list[WindowResult] | None = None) -> Any:
    """One :class:`eh_bag.identify.Identification` from the windows' ones.

    Per parameter, over the windows whose estimate is trusted (excited, off its bounds, from a fit that
    describes its data: :attr:`eh_bag.identify.Estimate.trusted`): the inverse-variance weighted mean (stderr
    s_i = CI_i / 1.96), its standard error sqrt(1 / sum 1/s_i^2) multiplied by the Birge ratio
    sqrt(chi^2 / (n - 1)) when the windows scatter more than their errors say (the load changes
    within a run, the fits' intervals are approximate): the error never claims more than the
    windows agree on. A parameter no window excites is not excited (its last value, base kept).
    One window: its result unchanged (a run of up to 1.5 windows is identified as a whole).
    """

    failed = failed or []
    if len(results) == 1 and not failed:
        return results[0]
    first = results[0]
    pooled = Identification({}, duration_s=float(sum(r.duration_s for r in results)))
    for name, template in first.estimates.items():
        excited = [
            r.estimates[name]
            for r in results
            if name in r.estimates
            and r.estimates[name].trusted
            and math.isfinite(r.estimates[name].ci)
            and r.estimates[name].ci > 0.0
        ]
        if not excited:
            last = results[-1].estimates.get(name, template)
            pooled.estimates[name] = last
            continue
        values = np.asarray([e.value for e in excited])
        sigma = np.asarray([e.ci / CI_SIGMAS for e in excited])
        weights = 1.0 / sigma**2
        mean = float(np.sum(weights * values) / np.sum(weights))
        stderr = math.sqrt(1.0 / float(np.sum(weights)))
        if values.size > 1:
            chi2 = float(np.sum(weights * (values - mean) ** 2)) / (values.size - 1)
            stderr *= math.sqrt(max(1.0, chi2))
        note = f"pooled over {values.size} of {len(results)} windows"
        pooled.estimates[name] = Estimate(
            name, mean, CI_SIGMAS * stderr, template.base, template.unit, excited=True, note=note
        )
    seen: dict[str, int] = {}
    for r in results:
        for warning in r.warnings:
            seen[warning.split(":")[0]] = seen.get(warning.split(":")[0], 0) + 1
    pooled.warnings = [f"{text} (in {n} of {len(results)} windows)" for text, n in seen.items()]
    pooled.warnings += [f"window at {w.start_s:.1f} s not identified: {w.error}" for w in failed]
    keys = set().union(*(r.fit.keys() for r in results))
    pooled.fit = {k: float(np.nanmedian([r.fit.get(k, math.nan) for r in results])) for k in sorted(keys)}
    pooled.fit["windows"] = float(len(results))
    return pooled


# --- eh-bag identify ------------------------------------------------------------------------------------


def missing_for_identification(run: StreamRun) -> list[str]:
    """The topics identification needs that the run read no usable sample of."""
    needed = (contract.JOINT_STATES, contract.LOAD_PRESSURE, contract.SPOOL, contract.SERVOVALVE_COMMAND)
    return [t.resolve(run.namespace) for t in needed if not run.accepted.get(t.resolve(run.namespace))]


def run_arrays(bag: Path | str, progress: bool = True) -> Any:
    """The run of ``bag`` as :class:`eh_bag.identify.RunArrays` (what ``eh-bag identify`` fits), read by
    the stream: only the five identification columns of the ticks are held, not the run's messages.
    BagError naming each needed topic that is missing or has no usable sample."""
    folder = Path(bag)
    run = StreamRun(folder)
    parts: dict[str, list[FloatArray]] = {name: [] for name in _ID_COLUMNS}
    for chunk in iter_rows(folder, run, progress=progress):
        for name in _ID_COLUMNS:
            parts[name].append(chunk[name])
    absent = missing_for_identification(run)
    if absent:
        raise BagError(f"{bag}: cannot identify without {', '.join(absent)}")
    columns = {name: np.concatenate(values) for name, values in parts.items()}
    stamps = columns["stamp"]

    period = control_period(stamps)
    windows = WindowedIdentification({}, lambda: run.mode)
    return windows._arrays(columns, period)
