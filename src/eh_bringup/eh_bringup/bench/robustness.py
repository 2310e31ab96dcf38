"""Robustness: 200 perturbed plants per controller, median and worst RMS error (issue 3).

``python -m eh_bringup.bench.robustness [--runs N] [--duration S] [--seed K] [--workers W]``

Each run draws, uniformly and from a fixed seed, the plant's mass (+-20 %),
alpha and gamma (+-30 %), the friction scale (x0.5..x2) and the sinusoidal
load amplitude scale (x0.5..x2); the controllers keep their nominal design
model (they do not know the perturbation). Every controller meets the same
200 plants, the same Chen reference and the paper's disturbance.

Speed: the closed loop of one run is compiled (numba) end to end: the
controller's own kernel (:mod:`eh_controller.core._kernels`, the very law
the Python classes call) and the plant's RK4 kernel
(``eh_plant_sim.core._kernels.advance``), with the reference sampled once
beforehand (it is the same for all runs). Runs are spread over the cores
with multiprocessing. :func:`closed_loop` reproduces the Python loop
(``eh_bringup.closed_loop.run``) to rounding; ``bench.controller`` prints
the difference.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_controller.core import _kernels as law
from eh_controller.core import delay as delay_law
from eh_controller.core.registry import CONTROLLER_KINDS, make_controller
from eh_plant_sim.core import _kernels as plant_kernels
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.core.plant import disturbance_array, plant_array

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

LAW_BCSM = 0
LAW_PID = 1
LAW_BCSM_DELAY = 2
"""The bcsm law designed for a known command delay (``delay.periods`` > 0, ``eh_controller.core.delay``)."""

EVALUATION_START = 2.0
"""Errors are measured for t >= 2 s (after the engagement blend), as in eh-sim."""

BLOW_UP = 1.0
"""|x1 - r| [m] beyond which a run is stopped and counted as diverged."""


@njit(cache=True)
def closed_loop(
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
    period: float,
    design_model: bool,
    references: FloatArray,
    errors: FloatArray,
    commands: FloatArray,
    delays: IntArray,
) -> int:
    """Run one closed loop in place; return the periods completed (fewer if it diverged).

    ``references`` is (n, 6): t, r, r_d1..r_d4. The plant state ``x`` (5
    values) advances with u held for one ``period`` per row; ``errors`` and
    ``commands`` receive x1 - r and u at each t_k.

    ``delays[k]`` is the number of whole periods the command computed at t_k
    takes to reach the plant (all zero: the offline loop, no latency). Over
    each period the plant applies the newest command that has arrived and
    holds the previous one until then, as the real-time simulator does
    (``eh_plant_sim`` applies the newest command it holds at each period).
    """
    n = int(references.shape[0])
    applied = -1
    for k in range(n):
        t = references[k, 0]
        r = references[k, 1]
        if kind == LAW_BCSM:
            u, _ = law.bcsm_step(
                c,
                s,
                x[0],
                x[1],
                x[2],
                x[3],
                r,
                references[k, 2],
                references[k, 3],
                references[k, 4],
                references[k, 5],
            )
        elif kind == LAW_BCSM_DELAY:
            u, _ = delay_law.delay_step(
                c,
                s,
                x[0],
                x[1],
                x[2],
                x[3],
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
                x[0],
                x[1],
                x[2],
                x[3],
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
        newest = k
        while newest > applied and newest + delays[newest] > k:
            newest -= 1
        applied = max(applied, newest)
        held = commands[applied] if applied >= 0 else 0.0
        if not plant_kernels.advance(x, memory, held, t, substeps, substep, per_sample, p, d, design_model):
            return k
    return n


def reference_table(config: SimulationConfig, duration: float) -> FloatArray:
    """The default Chen reference (reference.yaml), engaged at the plant's start, as an (n, 6) table."""
    from eh_msgs_py.config import config_file  # noqa: PLC0415 - keep the module import light
    from eh_msgs_py.params import load_yaml  # noqa: PLC0415
    from eh_reference.core import ReferenceConfig, make_reference  # noqa: PLC0415

    reference_config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    reference = make_reference(reference_config, start_position=config.initial_state[0], start_time=0.0)
    n = round(duration / config.control_period)
    table = np.empty((n, 6))
    for k in range(n):
        t = k * config.control_period
        sample = reference.sample(t)
        table[k] = (t, sample.r, sample.r_d1, sample.r_d2, sample.r_d3, sample.r_d4)
    return table


def controller_arrays(
    kind: str, preset: str | None = None, overrides: dict[str, Any] | None = None
) -> tuple[int, FloatArray, int]:
    """(law id, packed constants, state size) of a registry controller."""
    controller: Any = make_controller(kind, preset, overrides)
    if kind == "pid":
        return LAW_PID, controller.constants, law.T_SIZE
    if controller.config.delay.periods > 0:
        return LAW_BCSM_DELAY, controller.constants, delay_law.E_SIZE
    return LAW_BCSM, controller.constants, law.S_SIZE


def simulate(
    law_id: int,
    constants: FloatArray,
    state_size: int,
    config: SimulationConfig,
    references: FloatArray,
    delays: IntArray | None = None,
) -> tuple[FloatArray, FloatArray, int]:
    """One compiled closed loop from the config's initial state: (errors, commands, periods completed).

    ``delays``: per period, how many periods late its command reaches the plant (None: none).
    """
    state = np.zeros(state_size)
    if law_id in (LAW_BCSM, LAW_BCSM_DELAY):
        state[law.S_SPOOL] = math.nan
        state[law.S_LAST_X3] = math.nan
    x = np.asarray(config.initial_state, dtype=float).copy()
    memory = np.array([x[1], 0.0])
    n = references.shape[0]
    errors = np.full(n, np.nan)
    commands = np.full(n, np.nan)
    late = np.zeros(n, dtype=np.int64) if delays is None else np.asarray(delays, dtype=np.int64)
    if late.shape != (n,) or (late < 0).any():
        raise ValueError(f"delays must be {n} non-negative whole periods")
    done: int = closed_loop(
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
        config.control_period,
        False,
        references,
        errors,
        commands,
        late,
    )
    return errors, commands, int(done)


def rms_after(errors: FloatArray, done: int, period: float, start: float = EVALUATION_START) -> float:
    """RMS of the error for t >= start [m]; inf when the run diverged."""
    if done < errors.shape[0]:
        return math.inf
    window = errors[round(start / period) :]
    return float(np.sqrt(np.mean(window**2)))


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


def _init_worker(duration: float, kinds: tuple[str, ...]) -> None:
    config = load_simulation_config()
    _WORKER["config"] = config
    _WORKER["references"] = reference_table(config, duration)
    _WORKER["controllers"] = {kind: controller_arrays(kind) for kind in kinds}


def control_variation(
    commands: FloatArray, done: int, period: float, start: float = EVALUATION_START
) -> float:
    """Mean |u[k] - u[k-1]| per second for t >= start [1/s] (eh-sim's chattering measure); inf if diverged."""
    if done < commands.shape[0]:
        return math.inf
    window = commands[round(start / period) :]
    return float(np.mean(np.abs(np.diff(window)))) / period


def _run_one(job: tuple[str, tuple[float, ...]]) -> tuple[float, float]:
    kind, factors = job
    config = perturbed(_WORKER["config"], factors)
    law_id, constants, size = _WORKER["controllers"][kind]
    errors, commands, done = simulate(law_id, constants, size, config, _WORKER["references"])
    period = config.control_period
    return rms_after(errors, done, period), control_variation(commands, done, period)


def sweep(
    runs: int, duration: float, seed: int, workers: int, kinds: tuple[str, ...] = CONTROLLER_KINDS
) -> tuple[dict[str, list[tuple[float, float]]], float]:
    """(RMS error [m], control variation [1/s]) per controller on the same plants, and the wall time [s]."""
    draws = perturbations(runs, seed)
    jobs = [(kind, tuple(float(v) for v in row)) for kind in kinds for row in draws]
    start = time.perf_counter()
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(workers, _init_worker, (duration, kinds)) as pool:
            values = pool.map(_run_one, jobs, chunksize=max(1, len(jobs) // (8 * workers)))
    else:
        _init_worker(duration, kinds)
        values = [_run_one(job) for job in jobs]
    wall = time.perf_counter() - start
    out: dict[str, list[tuple[float, float]]] = {kind: [] for kind in kinds}
    for (kind, _), value in zip(jobs, values, strict=True):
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
