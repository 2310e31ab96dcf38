"""Lockstep throughput of the three-process loop: simulated seconds per wall second (printed only).

    python -m eh_bringup.bench.lockstep [--duration 10] [--controller bcsm-hinf]

Runs the lockstep loop (simulator, reference, controller as separate
processes over DDS, no recorder) and prints the wall time, the throughput
including start-up (process start, imports, JIT warm-up, discovery) and the
steady-state throughput the simulator reports on /diagnostics at the end.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from eh_bringup.bringup import CONTROLLER, RunOptions, run_stack
from eh_msgs_py import diagnostics as diag


def main(argv: list[str] | None = None) -> None:
    """Run once and print the figures."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.lockstep", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--controller", default="bcsm-hinf", help="controller kind (default bcsm-hinf)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="eh_bench_ls_") as tmp:
        result = run_stack(
            RunOptions(
                mode="lockstep",
                duration=args.duration,
                record=False,
                controller=args.controller,
                run_dir=Path(tmp),
                progress=False,
            )
        )
    plant = result.statuses.get(diag.PLANT_STATUS)
    steady = plant.number("sim_seconds_per_wall_second") if plant else None
    print(
        f"lockstep, {args.controller}, {args.duration:g} s simulated, load average {os.getloadavg()[0]:.1f}"
    )
    print(f"  completed: {result.completed}; wall {result.wall_time:.1f} s including start-up")
    print(f"  throughput incl. start-up: {args.duration / result.wall_time:.2f} sim s per wall s")
    if steady is not None:
        print(f"  simulator's own figure (since its start): {steady:.2f} sim s per wall s")
    cpu = ", ".join(f"{name} {sec:.1f} s" for name, sec in result.cpu_seconds.items())
    print(f"  CPU per process over the run: {cpu}")
    ticks = result.statuses.get(diag.CONTROLLER_STATUS)
    if ticks is not None:
        print(f"  controller ticks: {ticks.values.get(diag.KEY_TICKS_TOTAL, '?')} ({CONTROLLER.name})")


if __name__ == "__main__":
    main()
