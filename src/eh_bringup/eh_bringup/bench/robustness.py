"""Robustness: 200 perturbed plants per controller, median and worst RMS error (issue 3).

``python -m eh_bringup.bench.robustness [--runs N] [--duration S] [--seed K] [--workers W]``

Each run draws, uniformly and from a fixed seed, the plant's mass (+-20 %),
alpha and gamma (+-30 %), the friction scale (x0.5..x2) and the sinusoidal
load amplitude scale (x0.5..x2); the controllers keep their nominal design
model (they do not know the perturbation). Every controller meets the same
200 plants, the same Chen reference and the paper's disturbance.

Speed: the closed loop of one run is the compiled loop
(:func:`eh_bringup.closed_loop.simulate`):
the controller's own kernel (:mod:`eh_controller.core._kernels`, the very law
the Python classes call) and the plant's RK4 kernel
(``eh_plant_sim.core._kernels.advance``), with the reference sampled once
beforehand (it is the same for all runs). Runs are spread over the cores
with multiprocessing. The compiled loop reproduces the Python loop
(``eh_bringup.closed_loop.run``) to rounding; ``bench.controller`` prints
the difference.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from eh_bringup.closed_loop import (
    control_variation,
    controller_arrays,
    reference_table,
    rms_after,
    simulate,
)
from eh_bringup.offline import sensor_overrides
from eh_controller.core.registry import CONTROLLER_KINDS
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.sensors import SensorModel

FloatArray = npt.NDArray[np.float64]


def perturbations(runs: int, seed: int) -> FloatArray:
    """(runs, 5) factors: mass, alpha, gamma, friction scale, load amplitude scale."""
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [
            rng.uniform(0.8, 1.2, runs),
            rng.uniform(0.7, 1.3, runs),
            rng.uniform(0.7, 1.3, runs),
            rng.uniform(0.5, 2.0, runs),
            rng.uniform(0.5, 2.0, runs),
        ]
    )


def perturbed(config: SimulationConfig, factors: Sequence[float]) -> SimulationConfig:
    """The configuration with one draw of :func:`perturbations` applied."""
    mass, alpha, gamma, friction, load = factors
    plant = dataclasses.replace(
        config.plant,
        mass=config.plant.mass * mass,
        alpha=config.plant.alpha * alpha,
        gamma=config.plant.gamma * gamma,
    )
    disturbance = dataclasses.replace(config.disturbance, friction_scale=friction, load_scale=load)
    return dataclasses.replace(config, plant=plant, disturbance=disturbance)


_WORKER: dict[str, Any] = {}


def _init_worker(duration: float, kinds: tuple[str, ...], sensors: SensorModel | None) -> None:
    config = load_simulation_config()
    _WORKER["config"] = config
    _WORKER["sensors"] = sensors
    _WORKER["references"] = reference_table(config, duration)
    _WORKER["controllers"] = {
        kind: controller_arrays(kind)
        if sensors is None
        else controller_arrays(kind, None, sensor_overrides(kind, sensors, {}))
        for kind in kinds
    }


def _run_one(job: tuple[str, int, tuple[float, ...]]) -> tuple[float, float]:
    kind, index, factors = job
    config = perturbed(_WORKER["config"], factors)
    sensors: SensorModel | None = _WORKER["sensors"]
    arrays: tuple[int, FloatArray, int] = _WORKER["controllers"][kind]
    if sensors is None:
        errors, commands, done = simulate(*arrays, config, _WORKER["references"])
    else:
        errors, commands, done = simulate(
            *arrays,
            config,
            _WORKER["references"],
            sensors=dataclasses.replace(sensors, seed=sensors.seed + index),
            piston_velocity=False,
        )
    period = config.control_period
    return rms_after(errors, done, period), control_variation(commands, done, period)


def sweep(
    runs: int,
    duration: float,
    seed: int,
    workers: int,
    kinds: tuple[str, ...] = CONTROLLER_KINDS,
    sensors: SensorModel | None = None,
) -> tuple[dict[str, list[tuple[float, float]]], float]:
    """(RMS error [m], control variation [1/s]) per controller on the same plants, and the wall time [s].

    ``sensors``: the laws read this sensor model without a velocity sensor, plant i with the noise
    seed ``sensors.seed + i`` (``bench.sensors``); None: the true state.
    """
    draws = perturbations(runs, seed)
    jobs = [(kind, i, tuple(float(v) for v in row)) for kind in kinds for i, row in enumerate(draws)]
    start = time.perf_counter()
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(
            workers, _init_worker, (duration, kinds, sensors)
        ) as pool:
            values = pool.map(_run_one, jobs, chunksize=max(1, len(jobs) // (8 * workers)))
    else:
        _init_worker(duration, kinds, sensors)
        values = [_run_one(job) for job in jobs]
    wall = time.perf_counter() - start
    out: dict[str, list[tuple[float, float]]] = {kind: [] for kind in kinds}
    for (kind, _, _), value in zip(jobs, values, strict=True):
        out[kind].append(value)
    return out, wall


def main(argv: Sequence[str] | None = None) -> None:
    """Print median / 90th percentile / worst RMS per controller and the total wall time."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.robustness", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--runs", type=int, default=200, help="perturbed plants (default 200)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    parser.add_argument("--seed", type=int, default=20090901, help="seed of the draws")
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="processes (default: all cores)"
    )
    args = parser.parse_args(argv)
    # Compile (or load the cached kernels) before the clock starts, in the parent, so workers inherit them.
    config = load_simulation_config()
    simulate(*controller_arrays("pid"), config, reference_table(config, 0.01))
    simulate(*controller_arrays("bcsm-hinf"), config, reference_table(config, 0.01))
    results, wall = sweep(args.runs, args.duration, args.seed, args.workers)
    print(
        f"robustness: {args.runs} plants x {len(results)} controllers, {args.duration:g} s each, "
        f"seed {args.seed}; mass +-20 %, alpha/gamma +-30 %, friction x0.5..2, load amplitude x0.5..2"
    )
    print(
        f"{'controller':<12} {'median mm':>10} {'p90 mm':>10} {'worst mm':>10} {'diverged':>9} "
        f"{'du/s median':>12} {'du/s worst':>11}"
    )
    medians: dict[str, float] = {}
    for kind, values in results.items():
        data = np.asarray([rms for rms, _ in values])
        variation = np.asarray([du for _, du in values])
        finite = data[np.isfinite(data)]
        medians[kind] = float(np.median(data))
        worst = float(np.max(data))
        p90 = float(np.percentile(data, 90))
        print(
            f"{kind:<12} {medians[kind] * 1e3:10.4f} {p90 * 1e3:10.4f} {worst * 1e3:10.4f} "
            f"{data.size - finite.size:9d} {float(np.median(variation)):12.3f} "
            f"{float(np.max(variation)):11.3f}"
        )
    if "bcsm-hinf" in medians:
        for kind, value in medians.items():
            if kind != "bcsm-hinf":
                print(f"median RMS ratio {kind} / bcsm-hinf: {value / medians['bcsm-hinf']:.1f}x")
    total = args.runs * len(results)
    print(f"total wall time: {wall:.1f} s for {total} runs ({args.workers} workers; goal <= 60 s)")


if __name__ == "__main__":
    main()
