"""``eh-bag season``'s change detection against issue 31's detection goals, on tables of estimates.

- The measured table (``tests/bag/season_estimates.json``): the per-run estimates, standard errors and
  trust flags of the benchmark's simulated season (``python -m eh_bringup.bench season --only
  season``: three rigs of 20 runs of 8 s, rig sensors, a load that differs run to run; the drift rig's
  gamma -5 % per run from run 10, the step rig's Coulomb friction +50 % from run 12, the steady rig
  unchanged). The goals: the drift alarmed within 1 run of its onset, the step within 1 run, no other
  alarm (the unchanged parameters, the first-order valve's tau that followed gamma, the load).
- Synthetic seasons drawn like the measured estimates (relative standard errors, scatter beyond
  them, runs that do not excite a parameter), many seeds: the same goals as rates.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from eh_bag.season import HEALTH_PARAMETERS, LOAD_PARAMETERS, cusum_alarm, detect_changes

TABLE = Path(__file__).with_name("season_estimates.json")
RUNS = 20
DRIFT_ONSET = 10
STEP_ONSET = 12


def _measured() -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = json.loads(TABLE.read_text(encoding="utf-8"))["rows"]
    return rows


def test_measured_season_meets_the_detection_goals() -> None:
    rows = _measured()
    alarms = {(a.rig_id, a.parameter): a for a in detect_changes(rows)}
    assert set(alarms) == {("drift", "gamma"), ("step", "coulomb_friction")}, alarms
    drift = alarms[("drift", "gamma")]
    assert drift.kind == "drift"
    assert drift.first_bag == f"drift-{DRIFT_ONSET:02d}"
    assert drift.alarm_index <= DRIFT_ONSET + 1
    assert drift.change < -0.05
    step = alarms[("step", "coulomb_friction")]
    assert step.kind == "step"
    assert step.first_bag == f"step-{STEP_ONSET:02d}"
    assert step.alarm_index <= STEP_ONSET + 1
    assert step.change == pytest.approx(0.5, abs=0.1)


def test_load_is_reported_never_alarmed() -> None:
    """The load differs by up to 64 % from run to run in the measured season: never an alarm, not
    even when it steps (a load is the branch's, not the rig's)."""
    rows = _measured()
    for row in rows:
        if row["rig_id"] == "steady" and int(row["bag"][-2:]) >= STEP_ONSET:
            row["load_offset"] *= 2.0
    assert not [a for a in detect_changes(rows) if a.parameter in LOAD_PARAMETERS]
    assert not [a for a in detect_changes(rows) if a.rig_id == "steady"]


def _season(
    rng: np.random.Generator,
    truth: np.ndarray,
    se: float,
    excess: float,
    unusable: float,
    wide: float = 0.2,
) -> tuple[list[float], list[float]]:
    """Estimates of ``truth`` (one per run): stderrs around ``se`` of the first run's value (a share
    ``wide`` of the runs twice as uncertain), scatter ``excess`` x the stderr (loads and excitation),
    a share ``unusable`` of the runs not excited or not trusted (NaN)."""
    stderr = se * rng.uniform(0.7, 1.3, truth.size) * np.where(rng.random(truth.size) < wide, 2.0, 1.0)
    values = truth + abs(truth[0]) * excess * stderr * rng.standard_normal(truth.size)
    values[5:][rng.random(truth.size - 5) < unusable] = math.nan  # the baseline's runs are usable
    return values.tolist(), (abs(truth[0]) * stderr).tolist()


def _usable_after(values: list[float], onset: int, alarm: int) -> int:
    """How many usable runs after the onset's the alarm came (0: at the onset run)."""
    return sum(1 for i in range(onset + 1, alarm + 1) if math.isfinite(values[i]))


SEEDS = 200


def test_drift_of_five_percent_a_run_alarms_within_one_run_of_its_onset() -> None:
    """gamma-like (1.1 % stderr, scatter as the stderr says, as measured): the alarm within one run
    of the onset in 90 % of the seasons (measured 95 %), the onset placed at the drift's first or
    second run in 90 %."""
    rng = np.random.default_rng(311)
    truth = 7e8 * np.concatenate([np.ones(DRIFT_ONSET), 1.0 - 0.05 * np.arange(1, RUNS - DRIFT_ONSET + 1)])
    late = onset_late = 0
    for _ in range(SEEDS):
        values, errors = _season(rng, truth, 0.011, 1.0, 0.0, wide=0.0)
        found = cusum_alarm(values, errors)
        assert found is not None
        onset, at, _kind, change = found
        assert change < 0.0
        assert DRIFT_ONSET <= onset <= at
        late += at > DRIFT_ONSET + 1
        onset_late += onset > DRIFT_ONSET + 1
    assert late <= 0.10 * SEEDS, late
    assert onset_late <= 0.10 * SEEDS, onset_late


def test_step_of_fifty_percent_alarms_within_one_run() -> None:
    """Coulomb-friction-like (9 % stderr, one run in five twice that, the scatter 1.2x the stderr,
    a third of the runs unusable, as measured): the alarm at the step's run or the next usable one in
    40 % of the seasons (measured 48 %), within three usable runs in 78 % (84 %), a step in 70 %
    (80 %)."""
    rng = np.random.default_rng(312)
    truth = 98.0 * np.where(np.arange(RUNS) >= STEP_ONSET, 1.5, 1.0)
    within = within_three = steps = 0
    for _ in range(SEEDS):
        values, errors = _season(rng, truth, 0.09, 1.2, 0.3)
        found = cusum_alarm(values, errors)
        if found is None:
            continue
        onset, at, kind, change = found
        if onset >= STEP_ONSET:
            within += _usable_after(values, STEP_ONSET, at) <= 1
            within_three += _usable_after(values, STEP_ONSET, at) <= 3
            assert change > 0.0
        steps += kind == "step"
    assert within >= 0.40 * SEEDS, within
    assert within_three >= 0.78 * SEEDS, within_three
    assert steps >= 0.70 * SEEDS, steps


@pytest.mark.parametrize(
    ("se", "excess", "unusable", "bound"),
    [(0.011, 1.0, 0.0, 0.02), (0.09, 1.2, 0.3, 0.02), (0.03, 2.0, 0.05, 0.12), (0.2, 1.0, 0.3, 0.02)],
    ids=["gamma-like", "friction-like", "mass-like (scatter 2x its stderr)", "leakage-like"],
)
def test_unchanged_parameter_rarely_alarms_over_twenty_runs(
    se: float, excess: float, unusable: float, bound: float
) -> None:
    """An unchanged parameter over 20 runs: false alarms in at most 2 % of the seasons (measured
    0-0.5 %), 12 % when its scatter is twice what its stderr says (measured 9 %: the first runs
    estimate that ratio poorly)."""
    rng = np.random.default_rng(313)
    truth = np.full(RUNS, 1.0)
    alarms = 0
    for _ in range(SEEDS):
        values, errors = _season(rng, truth, se, excess, unusable)
        alarms += cusum_alarm(values, errors) is not None
    assert alarms <= bound * SEEDS, alarms


def test_one_outlier_never_alarms() -> None:
    """A single bad fit (10 stderr) after the baseline, anywhere, in runs that scatter by half their
    stderr: never an alarm on its own."""
    errors = [0.02] * RUNS
    for where in range(5, RUNS):
        values = [1.0 + 0.01 * (-1) ** i for i in range(RUNS)]
        values[where] = 1.2
        assert cusum_alarm(values, errors) is None, where


def test_health_parameters_are_the_rigs() -> None:
    assert not set(HEALTH_PARAMETERS) & set(LOAD_PARAMETERS)
