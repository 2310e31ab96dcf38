"""Benchmark: cost of advancing the simulation plant by one 1 ms period (issue 2 goal: <= 30 us median).

Variants, measured side by side in one run with the paper disturbance and a
multisine valve input:

- ``numba RK4 h=0.1 ms``: :class:`SimulationPlant` as shipped (the choice);
- ``numba RK4 h=0.05 ms``: the same with twice the sub-steps;
- ``kernel call only``: the compiled kernel called directly, without the
  Python ``step`` wrapper (its checks and the state copy);
- ``kernel dispatch, 0 sub-steps``: the bare cost of calling into numba, the
  floor no compiled integrator (exact discretisation included) goes below;
- ``interpreted RK4``: the same kernel run by CPython (``NUMBA_DISABLE_JIT=1``,
  in a subprocess);
- ``scipy solve_ivp RK45``: a general-purpose adaptive integrator per period.

Run: ``python -m eh_bringup.bench.plant [--steps N]``. Prints, asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np

from eh_plant_sim.core import SimulationConfig, SimulationPlant
from eh_plant_sim.core.plant import disturbance_array, plant_array

GOAL_US = 30.0


def valve_input(k: int) -> float:
    """Multisine valve command at period k [-] (the piston moves a few centimetres)."""
    t = k * 1e-3
    return 1e-3 * (math.sin(2 * math.pi * 1.3 * t) + 0.6 * math.sin(2 * math.pi * 3.7 * t + 1.0))


def time_calls(call: Callable[[int], object], count: int) -> list[float]:
    """Wall time [us] of each of ``count`` calls ``call(k)``."""
    samples = []
    clock = time.perf_counter_ns
    for k in range(count):
        begin = clock()
        call(k)
        samples.append((clock() - begin) * 1e-3)
    return samples


def plant_step(substeps: int) -> Callable[[int], object]:
    plant = SimulationPlant(SimulationConfig(substeps=substeps))
    return lambda k: plant.step(valve_input(k))


def kernel_call(substeps: int) -> Callable[[int], object]:
    from eh_plant_sim.core._kernels import advance  # noqa: PLC0415 - the compiled kernel itself

    config = SimulationConfig()
    state, memory = np.zeros(5), np.zeros(2)
    p, d = plant_array(config.plant), disturbance_array(config.disturbance)
    return lambda k: advance(state, memory, valve_input(k), k * 1e-3, substeps, 1e-4, 1, p, d, False)


def scipy_step() -> Callable[[int], object]:
    from scipy.integrate import solve_ivp  # noqa: PLC0415 - only this variant needs it

    plant = SimulationPlant(SimulationConfig())
    state = plant.state

    def call(k: int) -> None:
        nonlocal state
        u = valve_input(k)
        result = solve_ivp(
            lambda t, x: plant.state_derivative(x, u, t, 0.0),
            (k * 1e-3, (k + 1) * 1e-3),
            state,
            rtol=1e-8,
            atol=[1e-12, 1e-10, 1e-2, 1e-12, 1e-10],
        )
        state = result.y[:, -1]

    return call


INTERPRETED = """
import math, time
from eh_bringup.bench.plant import plant_step
step = plant_step(10)
out = []
for k in range({count}):
    begin = time.perf_counter_ns(); step(k); out.append((time.perf_counter_ns() - begin) * 1e-3)
print(" ".join(f"{{v:.3f}}" for v in out))
"""


def interpreted(count: int) -> list[float]:
    """Per-step cost [us] of the same kernel interpreted by CPython (in a subprocess)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    result = subprocess.run(
        [sys.executable, "-c", INTERPRETED.format(count=count)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
        timeout=600,
    )
    return [float(v) for v in result.stdout.split()]


def row(name: str, samples: list[float], note: str = "") -> str:
    ordered = sorted(samples)
    p90 = ordered[int(0.9 * (len(ordered) - 1))]
    return f"{name:32s} {statistics.median(samples):10.2f} {p90:10.2f} {len(samples):8d}  {note}"


def main(argv: list[str] | None = None) -> None:
    """Print median and p90 [us] per 1 ms plant step for each variant."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.plant", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--steps", type=int, default=20000, help="steps per compiled variant (default 20000)")
    args = parser.parse_args(argv)
    count = args.steps
    slow = max(50, count // 100)
    variants: list[tuple[str, Callable[[int], object], int, str]] = [
        ("numba RK4 h=0.1 ms (chosen)", plant_step(10), count, "SimulationPlant.step as shipped"),
        ("numba RK4 h=0.05 ms", plant_step(20), count, "substeps: 20"),
        ("kernel call only", kernel_call(10), count, "no Python wrapper"),
        ("kernel dispatch, 0 sub-steps", kernel_call(0), count, "call floor"),
        ("scipy solve_ivp RK45", scipy_step(), slow, "rtol 1e-8"),
    ]
    for _, call, _, _ in variants:  # compile / warm up outside the timing
        call(0)
    print(f"{'variant':32s} {'median us':>10s} {'p90 us':>10s} {'steps':>8s}  note")
    chosen = 0.0
    for name, call, n, note in variants:
        samples = time_calls(call, n)
        if name.endswith("(chosen)"):
            chosen = statistics.median(samples)
        print(row(name, samples, note), flush=True)
    print(row("interpreted RK4 (no JIT)", interpreted(slow), "NUMBA_DISABLE_JIT=1"), flush=True)
    verdict = "meets" if chosen <= GOAL_US else "misses"
    print(
        f"chosen: numba RK4 h=0.1 ms, {chosen:.2f} us median per 1 ms step "
        f"({verdict} the {GOAL_US:g} us goal)"
    )


if __name__ == "__main__":
    main()
