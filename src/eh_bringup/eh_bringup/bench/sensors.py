"""Tracking with the sensors a rig has: noise, quantisation, no velocity sensor (issue 15).

``python -m eh_bringup.bench.sensors [--duration S] [--runs N] [--workers W] [--no-robustness]``

Every run goes through the offline loop (``eh_bringup.closed_loop.run``, the
``eh-sim`` path) with the simulator's own sensor model
(``eh_plant_sim.sensors``, presets ideal / rig / poor, seeded), the paper's
disturbance, the Chen reference, 20 s, metrics over t >= 2 s. "no x2" is a
rig without a velocity sensor (x2 NaN: the law estimates it); the bcsm laws
get the preset's pressure noise as ``law.pressure_noise`` (as ``eh-sim
--sensors`` does), which sets their pressure-error estimate's bandwidth.

Tables: the goals of the issue (rig without x2: RMS <= 0.1 mm, max <= 1 mm,
control variation <= 3x the noise-free one; poor without x2: RMS <= 0.3
mm); the controllers and the baselines under each sensor set; the two
velocity estimators side by side (closed loop, and their x2 error along
the rig run's readings); the cost of one controller step with the
estimator; the robustness Monte Carlo of ``bench.robustness`` (same draws)
with rig sensors and no velocity sensor, each plant with its own noise
seed (``--runs`` plants, default 200), on the compiled loop
(``eh_bringup.closed_loop.simulate``: the laws' and the plant's kernels, the
sensor model's own draws and :func:`eh_plant_sim.sensors.quantise`), checked
against the offline loop on the nominal plant.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from eh_bag.metrics import tracking_metrics
from eh_bringup.bench.robustness import sweep
from eh_bringup.bench.stepcost import step_cost
from eh_bringup.closed_loop import (
    Trace,
    controller_arrays,
    nominal_loop,
    reference_table,
    rms_after,
    run,
    simulate,
)
from eh_bringup.offline import sensor_overrides
from eh_controller.core.config import VelocityEstimation
from eh_controller.core.estimator import VelocityEstimator
from eh_controller.core.registry import make_controller
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.sensors import SensorModel, Sensors, load_sensor_model

FloatArray = npt.NDArray[np.float64]

START = 2.0
"""Metrics window start [s], as eh-sim."""

KINDS = ("bcsm-hinf", "bcsm-ref13", "pid")

CASES: tuple[tuple[str, str, bool], ...] = (
    ("ideal", "ideal", True),
    ("ideal, no x2", "ideal", False),
    ("rig, x2 tachometer", "rig", True),
    ("rig, no x2", "rig", False),
    ("poor, no x2", "poor", False),
)
"""(label, sensor preset, velocity measured) of the tables."""


def closed_loop(
    kind: str,
    sensors: SensorModel,
    piston_velocity: bool,
    overrides: dict[str, Any] | None = None,
    config: SimulationConfig | None = None,
    duration: float = 20.0,
) -> tuple[dict[str, float], Trace | None]:
    """Metrics (t >= 2 s) and trace of one offline run of ``kind`` under ``sensors`` (None: it diverged)."""
    plant, reference = nominal_loop(config)
    controller: Any = make_controller(kind, None, sensor_overrides(kind, sensors, dict(overrides or {})))
    reader = None if sensors == SensorModel() else Sensors(sensors)
    try:
        trace = run(plant, reference, controller, duration, False, reader, piston_velocity)
    except ValueError:  # the plant core refuses a state that left the floating-point range
        return {"rms_error_m": math.inf, "max_error_m": math.inf, "control_variation": math.inf}, None
    metrics = tracking_metrics(
        trace.t,
        trace.r,
        trace.x1,
        trace.u,
        trace.control_period,
        u_max=controller.config.u_max,
        t_start=START,
    )
    return metrics, trace


def _row(label: str, metrics: dict[str, float]) -> str:
    return (
        f"{label:<34} {metrics['rms_error_m'] * 1e3:9.4f} {metrics['max_error_m'] * 1e3:9.3f} "
        f"{metrics['control_variation']:9.4f} {metrics.get('saturated_fraction', math.nan) * 100:6.1f}"
    )


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


HEADER = f"{'':<34} {'RMS mm':>9} {'max mm':>9} {'du/s':>9} {'sat %':>6}"


def estimate_error(trace: Trace, sensors: SensorModel, estimation: VelocityEstimation) -> tuple[float, float]:
    """(RMS, max) [m/s] of an estimator's x2 error along a run's readings (t >= 2 s)."""
    reader = Sensors(sensors)
    estimator = VelocityEstimator(estimation, sample_time=trace.control_period)
    errors = np.empty(len(trace))
    for k in range(len(trace)):
        m1, _, m3, _ = reader.read(k, trace.x1[k], trace.x2[k], trace.x3[k], trace.x4[k])
        errors[k] = estimator.update(m1, math.nan, m3) - trace.x2[k]
    window = errors[round(START / trace.control_period) :]
    return float(np.sqrt(np.mean(window**2))), float(np.max(np.abs(window)))


def simulate_sensed(
    kind: str, sensors: SensorModel, config: SimulationConfig, references: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """(errors x1 - r [m], commands, periods completed) of ``kind`` without a velocity sensor, compiled."""
    arrays = controller_arrays(kind, None, sensor_overrides(kind, sensors, {}))
    return simulate(*arrays, config, references, sensors=sensors, piston_velocity=False)


def main(argv: Sequence[str] | None = None) -> None:
    """Print the goal lines, the sensor tables, the estimators, the step cost and the Monte Carlo."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.sensors", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    parser.add_argument("--runs", type=int, default=200, help="Monte Carlo plants (default 200; 0: skip)")
    parser.add_argument(
        "--seed", type=int, default=20090901, help="seed of the plant draws (bench.robustness)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="Monte Carlo processes")
    args = parser.parse_args(argv)
    presets = {name: load_sensor_model(name) for name in ("ideal", "rig", "poor")}
    results: dict[tuple[str, str], dict[str, float]] = {}
    traces: dict[tuple[str, str], Trace | None] = {}
    for kind in KINDS:
        for label, preset, velocity in CASES:
            results[kind, label], traces[kind, label] = closed_loop(
                kind, presets[preset], velocity, duration=args.duration
            )
    print(
        f"sensors: offline loop, {args.duration:g} s, paper disturbance, Chen reference, "
        f"errors t >= {START:g} s"
    )
    ideal = results["bcsm-hinf", "ideal"]
    rig = results["bcsm-hinf", "rig, no x2"]
    poor = results["bcsm-hinf", "poor, no x2"]
    ratio = rig["control_variation"] / ideal["control_variation"]
    print("goals (bcsm-hinf, default estimator):")
    print(
        f"  rig, no x2: RMS {rig['rms_error_m'] * 1e3:.4f} mm (<= 0.1: {_met(rig['rms_error_m'] <= 1e-4)}), "
        f"max {rig['max_error_m'] * 1e3:.3f} mm (<= 1: {_met(rig['max_error_m'] <= 1e-3)}), "
        f"control variation {rig['control_variation']:.4f} /s = {ratio:.2f}x noise-free "
        f"{ideal['control_variation']:.4f} (<= 3x: {_met(ratio <= 3.0)})"
    )
    print(
        f"  poor, no x2: RMS {poor['rms_error_m'] * 1e3:.4f} mm (<= 0.3: {_met(poor['rms_error_m'] <= 3e-4)})"
    )
    for kind in KINDS:
        print(f"\n{kind}\n{HEADER}")
        for label, _, _ in CASES:
            print(_row(label, results[kind, label]))
    print(
        "\nvelocity estimators (bcsm-hinf, closed loop; x2 error along the rig run through the row's "
        "sensors, t >= 2 s)"
    )
    print(f"{HEADER} {'x2 RMS mm/s':>12} {'x2 max mm/s':>12}")
    rig_trace = traces["bcsm-hinf", "rig, no x2"]
    assert rig_trace is not None
    for source in ("observer", "levant"):
        for preset in ("ideal", "rig"):
            metrics, _ = closed_loop(
                "bcsm-hinf", presets[preset], False, {"velocity.source": source}, duration=args.duration
            )
            error = estimate_error(rig_trace, presets[preset], VelocityEstimation(source=source))
            print(
                _row(f"{source}, {preset} sensors", metrics)
                + f" {error[0] * 1e3:12.3f} {error[1] * 1e3:12.3f}"
            )
    metrics, _ = closed_loop(
        "bcsm-hinf", presets["rig"], True, {"velocity.always": True}, duration=args.duration
    )
    print(_row("observer always (rig, tachometer)", metrics))
    trace = traces["bcsm-hinf", "ideal"]
    assert trace is not None
    measured = step_cost(make_controller("bcsm-hinf"), trace)
    estimated = step_cost(make_controller("bcsm-hinf"), trace, piston_velocity=False)
    print(
        f"\none controller step (bcsm-hinf, median): {measured * 1e6:.2f} us measured x2, "
        f"{estimated * 1e6:.2f} us estimated (goal <= 20 us)"
    )
    if args.runs <= 0:
        return
    rig_sensors = presets["rig"]
    config = load_simulation_config()
    references = reference_table(config, args.duration)
    # Compile before the clock starts (workers inherit it), and check the compiled loop against eh-sim's.
    errors, _, done = simulate_sensed("bcsm-hinf", rig_sensors, config, references)
    compiled = rms_after(errors, done, config.control_period)
    mc, wall = sweep(args.runs, args.duration, args.seed, args.workers, KINDS, rig_sensors)
    print(
        f"\nrobustness with rig sensors, no x2: {args.runs} plants x {len(KINDS)} controllers "
        f"(bench.robustness draws, seed {args.seed}), {args.duration:g} s each, compiled loop "
        f"(nominal plant: {compiled * 1e3:.6f} mm RMS, offline loop {rig['rms_error_m'] * 1e3:.6f} mm)"
    )
    print(
        f"{'controller':<12} {'median mm':>10} {'p90 mm':>10} {'worst mm':>10} {'du/s median':>12} "
        f"{'du/s max':>9}"
    )
    for kind, values in mc.items():
        rms = np.asarray([v[0] for v in values])
        du = np.asarray([v[1] for v in values])
        p90 = np.percentile(rms, 90)
        print(
            f"{kind:<12} {np.median(rms) * 1e3:10.4f} {p90 * 1e3:10.4f} {np.max(rms) * 1e3:10.4f} "
            f"{np.median(du):12.4f} {np.max(du):9.4f}"
        )
    print(f"wall time {wall:.1f} s for {args.runs * len(KINDS)} runs on {args.workers} workers")


if __name__ == "__main__":
    main()
