"""Lockstep throughput of the three-process loop: simulated seconds per wall second (printed only).

    python -m eh_bringup.bench.lockstep [--duration 10] [--controller bcsm-hinf] [--repeats 1]

Runs the lockstep loop (simulator, reference, controller as separate
processes over DDS, no recorder) side by side in two variants of the
reference node's ``lookahead_steps``:

- ``lookahead 0``: the reference answers each /clock t_k with ref(t_k), so a
  step waits for three DDS hops (simulator -> reference -> controller ->
  simulator);
- ``lookahead 1`` (the default): ref(t_k+1) is sent on /clock t_k, so the
  reference is off the critical path (two hops per step).

Per run: the steady-state throughput the simulator reports on /diagnostics
(simulated time over wall time since its first step), the throughput
including start-up (process start, imports, JIT warm-up, discovery,
shutdown), and the CPU seconds of the three processes over the run (the
simulator's from its last /diagnostics report: it exits first).
With ``--repeats N`` the variants alternate N times and the medians are
printed too.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
from pathlib import Path

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, run_stack
from eh_msgs_py import diagnostics as diag

VARIANTS = {"lookahead 0": 0, "lookahead 1": 1}


def run_once(duration: float, controller: str, lookahead: int) -> dict[str, float]:
    """One lockstep run; its throughput figures and CPU seconds."""
    with tempfile.TemporaryDirectory(prefix="eh_bench_ls_") as tmp:
        result = run_stack(
            RunOptions(
                mode="lockstep",
                duration=duration,
                record=False,
                controller=controller,
                run_dir=Path(tmp),
                progress=False,
                node_params={REFERENCE.name: {"lookahead_steps": lookahead}},
            )
        )
    plant = result.statuses.get(diag.PLANT_STATUS)
    steady = plant.number("sim_seconds_per_wall_second") if plant else None
    return {
        "completed": float(result.completed),
        "steady": steady if steady is not None else math.nan,
        "overall": duration / result.wall_time,
        "cpu_controller": result.cpu_seconds.get(CONTROLLER.name, math.nan),
        "cpu_reference": result.cpu_seconds.get(REFERENCE.name, math.nan),
        "cpu_simulator": result.cpu_seconds.get(SIMULATOR.name, math.nan),
    }


def main(argv: list[str] | None = None) -> None:
    """Run the variants and print one line per run, then the medians."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.lockstep", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--controller", default="bcsm-hinf", help="controller kind (default bcsm-hinf)")
    parser.add_argument("--repeats", type=int, default=1, help="alternate the variants N times (default 1)")
    args = parser.parse_args(argv)
    print(
        f"lockstep, {args.controller}, {args.duration:g} s simulated per run, "
        f"load average {os.getloadavg()[0]:.1f} at start"
    )
    columns = f"{'steady':>8s} {'incl. start-up':>15s} {'CPU controller':>15s} {'CPU reference':>14s}"
    columns += f" {'CPU simulator':>14s}"
    print(f"{'variant':12s} {columns}")
    figures: dict[str, list[dict[str, float]]] = {name: [] for name in VARIANTS}
    for _ in range(max(1, args.repeats)):
        for name, lookahead in VARIANTS.items():
            f = run_once(args.duration, args.controller, lookahead)
            figures[name].append(f)
            note = "" if f["completed"] else "  (did not complete)"
            print(
                f"{name:12s} {f['steady']:7.2f}x {f['overall']:14.2f}x {f['cpu_controller']:14.1f}s "
                f"{f['cpu_reference']:13.1f}s {f['cpu_simulator']:13.1f}s{note}",
                flush=True,
            )
    if args.repeats > 1:
        for name, runs in figures.items():
            steady = statistics.median(r["steady"] for r in runs)
            overall = statistics.median(r["overall"] for r in runs)
            print(f"median {name}: steady {steady:.2f}x, incl. start-up {overall:.2f}x ({len(runs)} runs)")
    # The machine's speed drifts between rounds; the ratio within a round is the robust figure.
    ratios = [
        one["steady"] / zero["steady"]
        for zero, one in zip(figures["lookahead 0"], figures["lookahead 1"], strict=True)
        if zero["steady"] > 0
    ]
    if ratios:
        listed = ", ".join(f"{r:.2f}" for r in ratios)
        print(f"steady lookahead 1 / lookahead 0 per round: {listed}; median {statistics.median(ratios):.2f}")
    print("x = simulated seconds per wall second; steady = the simulator's figure since its first step")


if __name__ == "__main__":
    main()
