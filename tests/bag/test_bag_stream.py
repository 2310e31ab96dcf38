"""The streaming reader (eh_bag.stream, eh_bag.batchdecode) against the whole-run reader, and the
season's change detection (eh_bag.season) on made-up estimates: no ROS, fast."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_bag_cli import (  # type: ignore[import-not-found]
    PERIOD_NS,
    Recording,
    _joint,
    _pressure,
    closed_loop_rows,
    simple_rows,
    write_run,
)

from eh_bag.identify.windows import pool_estimates
from eh_bag.report import make_report, make_report_batch
from eh_bag.season import cusum_alarm, detect_changes
from eh_bag.stream import StreamRun, iter_rows
from eh_msgs_py import topics as contract


def _same_documents(bag: Path) -> None:
    batch = make_report_batch(bag, None, progress=False).document()
    stream = make_report(bag, None, progress=False).document()
    metrics_b, metrics_s = batch.pop("metrics"), stream.pop("metrics")
    assert stream == batch
    assert (metrics_b is None) == (metrics_s is None)
    if metrics_b is not None:
        assert metrics_s == pytest.approx(metrics_b, rel=1e-9, abs=1e-15)


def test_streaming_report_equals_the_whole_run_report(tmp_path: Path) -> None:
    _same_documents(write_run(tmp_path / "loop", closed_loop_rows(0.6)))
    # A tick without samples (gap), a missing topic, a spool without velocity.
    _same_documents(write_run(tmp_path / "gap", simple_rows(3000), gap_at=1500))
    _same_documents(
        write_run(
            tmp_path / "missing",
            simple_rows(2500),
            skip=(contract.DIAGNOSTICS, contract.LOAD_PRESSURE),
            spool_velocity=False,
        )
    )


def test_rejected_values_keep_their_reasons_in_batches(tmp_path: Path) -> None:
    rows = simple_rows(3000)
    bad = list(rows[1000])
    bad[6] = 5.0  # x1 far beyond the piston's range: the contract rejects it (out_of_range)
    rows[1000] = tuple(bad)
    bad = list(rows[2000])
    bad[11] = math.nan  # a non-finite command
    rows[2000] = tuple(bad)
    bag = write_run(tmp_path / "bad", rows)
    stream = make_report(bag, None, progress=False)
    assert stream.rejected == {
        "/eh/joint_states": {"out_of_range": 1},
        "/eh/servovalve_command": {"non_finite": 1},
    }
    _same_documents(bag)


def _sparse_piston_bag(path: Path, ticks: int = 600) -> Path:
    """Every topic each tick but joint_states, which comes every 7th tick only (a tick then takes the
    newest sample before it, possibly from an earlier chunk)."""
    rec = Recording(path)
    for k in range(ticks):
        ns = k * PERIOD_NS
        r = 0.01 * math.sin(k * 1e-3)
        rec.put(contract.REFERENCE, ns, _joint(ns, contract.REFERENCE_NAMES, [r, 0.0, 0.0, 0.0, 0.0]))
        if k % 7 == 0:
            rec.put(contract.JOINT_STATES, ns, _joint(ns, [contract.PISTON_JOINT], [r + 1e-4 * k], [0.0]))
        rec.put(contract.LOAD_PRESSURE, ns, _pressure(ns, 1e5 + k))
        rec.put(contract.SPOOL, ns, _joint(ns, [contract.SPOOL_JOINT], [1e-5], [0.0]))
        rec.put(contract.SERVOVALVE_COMMAND, ns, _joint(ns, [contract.SERVOVALVE_JOINT], effort=[1e-3 * k]))
    rec.close()
    return path


def test_chunk_boundaries_do_not_change_the_trace(tmp_path: Path) -> None:
    for bag in (
        write_run(tmp_path / "loop", closed_loop_rows(0.6), gap_at=300),
        _sparse_piston_bag(tmp_path / "sparse"),
    ):
        _same_traces(bag)
    # Against the whole-run aligner too, where a tick takes an older sample.
    from eh_bag.align import align
    from eh_bag.bagread import load_run

    whole = align(load_run(tmp_path / "sparse", progress=False))
    run = StreamRun(tmp_path / "sparse")
    chunks = list(iter_rows(tmp_path / "sparse", run, chunk_ticks=37, progress=False))
    np.testing.assert_array_equal(np.concatenate([c["x1"] for c in chunks]), whole["x1"])


def _same_traces(bag: Path) -> None:
    traces = []
    for chunk_ticks in (37, 20_000):
        run = StreamRun(bag)
        chunks = list(iter_rows(bag, run, chunk_ticks=chunk_ticks, progress=False))
        traces.append({k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]})
        assert run.dropped_out_of_order == 0
    for name, values in traces[1].items():
        np.testing.assert_array_equal(traces[0][name], values, err_msg=name)


def test_cusum_alarms_at_a_step_and_a_drift_never_at_one_outlier() -> None:
    rng = np.random.default_rng(3)
    noise = 1.0 + 0.01 * rng.standard_normal(20)
    errors = np.full(20, 0.005)
    steady = noise.copy()
    steady[12] = 1.5  # one bad fit
    assert cusum_alarm(steady.tolist(), errors.tolist()) is None
    step = noise.copy()
    step[10:] *= 1.5
    found = cusum_alarm(step.tolist(), errors.tolist())
    assert found is not None
    onset, at, kind, change = found
    assert (onset, kind) == (10, "step")
    assert 10 <= at <= 11  # within one run (here at once: run 9 is 2.5 sigma high by chance)
    assert change == pytest.approx(0.5, abs=0.05)
    drift = noise * np.concatenate([np.ones(10), 1.0 - 0.05 * np.arange(1, 11)])
    found = cusum_alarm(drift.tolist(), errors.tolist())
    assert found is not None
    onset, at, kind, change = found
    assert kind == "drift"
    assert onset in (10, 11)  # the first or second run of the drift
    # The noise (1 %) is twice the stderrs (0.5 %): the baseline's Birge ratio scales the z-scores by
    # about 2, so a 5 %-per-run drift is some 2.5 sigma a run here and alarms at its third run.
    assert at <= 12
    assert change < -0.05


def test_load_is_never_alarmed_and_unexcited_runs_are_left_out() -> None:
    rows = []
    for i in range(12):
        rows.append(
            {
                "bag": f"/b/{i}",
                "rig_id": "r",
                "error": "",
                "load_offset": 1000.0 * (2.0 if i > 6 else 1.0),
                "load_offset_excited": True,
                "gamma": 7e8 * (0.5 if i > 6 else 1.0),
                "gamma_stderr": 1e6,
                "gamma_excited": i <= 6,  # the changed runs did not excite gamma
            }
        )
    assert detect_changes(rows) == []


def test_pooled_estimate_is_inverse_variance_weighted_with_the_scatter() -> None:
    from eh_bag.identify import CI_SIGMAS, Estimate, Identification

    def one(value: float, sigma: float) -> Identification:
        return Identification({"m": Estimate("m", value, CI_SIGMAS * sigma, 24.0, "kg")}, duration_s=60.0)

    agree = pool_estimates([one(24.0, 1.0), one(25.0, 1.0)])
    assert agree.estimates["m"].value == pytest.approx(24.5)
    assert agree.estimates["m"].ci / CI_SIGMAS == pytest.approx(math.sqrt(0.5))
    scatter = pool_estimates([one(20.0, 0.1), one(30.0, 0.1)])
    # chi^2 / dof = 5000: the error is the windows' disagreement, not their claimed 0.07 kg.
    assert scatter.estimates["m"].ci / CI_SIGMAS == pytest.approx(5.0, rel=1e-6)
    assert pool_estimates([one(24.0, 1.0), one(25.0, 1.0)]).duration_s == 120.0
