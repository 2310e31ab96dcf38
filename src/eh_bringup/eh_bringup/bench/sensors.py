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
seed (``--runs`` plants, default 200), on a compiled loop
(:func:`sensed_loop`: the laws' and the plant's kernels, the sensor model's
own draws and :func:`eh_plant_sim.sensors.quantise`), checked against the
offline loop on the nominal plant.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing
import os
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_bag.metrics import tracking_metrics
from eh_bringup.bench.robustness import (
    BLOW_UP,
    LAW_BCSM,
    control_variation,
    controller_arrays,
    perturbations,
    perturbed,
    reference_table,
    rms_after,
)
from eh_bringup.closed_loop import Trace, run
from eh_bringup.offline import sensor_overrides
from eh_controller.core import _kernels as law
from eh_controller.core.config import VelocityEstimation
from eh_controller.core.estimator import VelocityEstimator
from eh_controller.core.registry import make_controller
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import _kernels as plant_kernels
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.core.plant import SimulationPlant, disturbance_array, plant_array
from eh_plant_sim.sensors import (
    SensorModel,
    Sensors,
    load_sensor_model,
    noise_table,
    quantisation_steps,
    quantise,
)
from eh_reference.core import ReferenceConfig, make_reference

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
    plant = SimulationPlant(load_simulation_config() if config is None else config)
    reference_config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    reference = make_reference(reference_config, start_position=float(plant.state[0]), start_time=plant.time)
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


def step_cost(kind: str, piston_velocity: bool, trace: Trace) -> float:
    """Median wall time [s] of one ``Controller.step`` along a recorded run (x2 NaN: with the estimator)."""
    controller = make_controller(kind)
    clock = time.perf_counter_ns
    samples = []
    for k in range(len(trace)):
        m = Measurement(
            trace.t[k], trace.x1[k], trace.x2[k] if piston_velocity else math.nan, trace.x3[k], trace.x4[k]
        )
        r = ReferenceSample(
            trace.t[k], trace.r[k], trace.r_d1[k], trace.r_d2[k], trace.r_d3[k], trace.r_d4[k]
        )
        begin = clock()
        controller.step(m, r)
        samples.append(clock() - begin)
    return statistics.median(samples) * 1e-9


@njit(cache=True)
def sensed_loop(
    kind: int,
    c: FloatArray,
    s: FloatArray,
    x: FloatArray,
    memory: FloatArray,
    p: FloatArray,
    d: FloatArray,
    substeps: int,
    substep: float,
    per_sample: int,
    references: FloatArray,
    noise: FloatArray,
    steps: FloatArray,
    errors: FloatArray,
    commands: FloatArray,
) -> int:
    """One compiled closed loop without a velocity sensor; return the periods completed.

    As :func:`eh_bringup.bench.robustness.closed_loop` without delays, with the readings of the
    sensor model: reading k of x_i is ``quantise(x_i + noise[k, i], steps[i])``
    (:func:`eh_plant_sim.sensors.noise_table`, the simulator's own draws), and x2 NaN.
    """
    n = int(references.shape[0])
    for k in range(n):
        t = references[k, 0]
        r = references[k, 1]
        m1 = quantise(x[0] + noise[k, 0], steps[0])
        m3 = quantise(x[2] + noise[k, 2], steps[2])
        m4 = quantise(x[3] + noise[k, 3], steps[3])
        if kind == LAW_BCSM:
            u, _ = law.bcsm_step(
                c,
                s,
                m1,
                math.nan,
                m3,
                m4,
                r,
                references[k, 2],
                references[k, 3],
                references[k, 4],
                references[k, 5],
            )
        else:
            u, _ = law.pid_step(
                c,
                s,
                m1,
                math.nan,
                m3,
                m4,
                r,
                references[k, 2],
                references[k, 3],
                references[k, 4],
                references[k, 5],
            )
        errors[k] = x[0] - r
        commands[k] = u
        if not abs(errors[k]) < BLOW_UP:
            return k
        if not plant_kernels.advance(x, memory, u, t, substeps, substep, per_sample, p, d, False):
            return k
    return n


def simulate_sensed(
    kind: str, sensors: SensorModel, config: SimulationConfig, references: FloatArray
) -> tuple[FloatArray, FloatArray, int]:
    """(errors x1 - r [m], commands, periods completed) of ``kind`` without a velocity sensor, compiled."""
    law_id, constants, size = controller_arrays(kind, None, sensor_overrides(kind, sensors, {}))
    state = np.zeros(size)
    if law_id == LAW_BCSM:
        state[law.S_SPOOL] = math.nan
        state[law.S_LAST_X3] = math.nan
    x = np.asarray(config.initial_state, dtype=float).copy()
    memory = np.array([x[1], 0.0])
    n = references.shape[0]
    errors = np.full(n, np.nan)
    commands = np.full(n, np.nan)
    done: int = sensed_loop(
        law_id,
        constants,
        state,
        x,
        memory,
        plant_array(config.plant),
        disturbance_array(config.disturbance),
        config.substeps,
        config.substep,
        config.substeps_per_friction_sample,
        references,
        noise_table(sensors, n),
        quantisation_steps(sensors),
        errors,
        commands,
    )
    return errors, commands, int(done)


_WORKER: dict[str, Any] = {}


def _monte_carlo_run(job: tuple[str, int, tuple[float, ...]]) -> tuple[float, float]:
    kind, index, factors = job
    sensors = dataclasses.replace(_WORKER["sensors"], seed=_WORKER["sensors"].seed + index)
    config = perturbed(_WORKER["config"], factors)
    errors, commands, done = simulate_sensed(kind, sensors, config, _WORKER["references"])
    period = config.control_period
    return rms_after(errors, done, period), control_variation(commands, done, period)


def _init(sensors: SensorModel, duration: float) -> None:
    _WORKER["sensors"] = sensors
    _WORKER["config"] = load_simulation_config()
    _WORKER["references"] = reference_table(_WORKER["config"], duration)


def monte_carlo(
    runs: int, seed: int, workers: int, sensors: SensorModel, duration: float
) -> tuple[dict[str, list[tuple[float, float]]], float]:
    """(RMS [m], control variation [1/s]) per controller over ``runs`` perturbed plants, and the wall time."""
    draws = perturbations(runs, seed)
    jobs = [(kind, i, tuple(float(v) for v in row)) for kind in KINDS for i, row in enumerate(draws)]
    begin = time.perf_counter()
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(workers, _init, (sensors, duration)) as pool:
            values = pool.map(_monte_carlo_run, jobs, chunksize=max(1, len(jobs) // (8 * workers)))
    else:
        _init(sensors, duration)
        values = [_monte_carlo_run(job) for job in jobs]
    out: dict[str, list[tuple[float, float]]] = {kind: [] for kind in KINDS}
    for (kind, _, _), value in zip(jobs, values, strict=True):
        out[kind].append(value)
    return out, time.perf_counter() - begin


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
    measured, estimated = step_cost("bcsm-hinf", True, trace), step_cost("bcsm-hinf", False, trace)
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
    mc, wall = monte_carlo(args.runs, args.seed, args.workers, rig_sensors, args.duration)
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
