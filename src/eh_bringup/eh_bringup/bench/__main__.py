"""Run the benchmarks: ``python -m eh_bringup.bench [NAME ...]`` (``make bench`` runs all).

Every benchmark prints its figures (medians, percentiles, ratios measured
side by side in one run) and asserts nothing: timings on a shared 2-core
machine vary from run to run, so they are reported, not tested.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

BENCHMARKS: dict[str, str] = {
    "plant": "one 1 ms plant step: cost per variant (issue 2)",
    "reference": "Chen reference: integration error, cost per sample, statistics (issue 2)",
    "controller": "tracking per controller and the naive sampled law; step cost (issue 3)",
    "closed_loop": "20 s offline closed loop: speed against real time (issue 3)",
    "delay": "tracking when every command is applied 0..3 periods late (issues 3, 4)",
    "robustness": "200 perturbed plants per controller: median/worst RMS (issue 3)",
    "sensors": "rig sensors, no velocity sensor: goals, estimators, Monte Carlo (issue 15)",
    "identify": "identify the plant from a 20 s bag: time, accuracy, identified vs paper design (issue 16)",
    "loop": "eh-bringup's real-time run per layout, idle and with a CPU hog; lockstep speed (issues 12, 13)",
    "realtime": "1 kHz real-time loop: ticks on time, jitter, latency, CPU (issue 4)",
    "lockstep": "three-process lockstep loop: sim seconds per wall second (issue 4)",
    "recorder": "recorder under 1 kHz load on every topic: drops, throughput, CPU (issue 5)",
    "faults": "SIGKILL of each loop process: survivors' reaction, profile vs none, DDS CPU (issue 11)",
}


def main(argv: list[str] | None = None) -> int:
    """Run the named benchmarks (all by default) one after the other."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench",
        description="Run the EH stack's benchmarks; each prints a table of measured figures.",
        epilog="\n".join(f"  {name:12s} {text}" for name, text in BENCHMARKS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("names", nargs="*", metavar="NAME", help="benchmarks to run (default: all)")
    args = parser.parse_args(argv)
    unknown = [name for name in args.names if name not in BENCHMARKS]
    if unknown:
        parser.error(f"unknown benchmark {unknown[0]!r}; choose from {', '.join(BENCHMARKS)}")
    failed: list[str] = []
    for name in args.names or list(BENCHMARKS):
        print(f"\n=== bench {name}: {BENCHMARKS[name]} ===", flush=True)
        start = time.perf_counter()
        try:
            module = importlib.import_module(f"eh_bringup.bench.{name}")
            # Each benchmark parses its own options; run it with its defaults.
            sys.argv = [f"eh_bringup.bench.{name}"]
            module.main()
        except Exception as err:  # one failing benchmark must not hide the others
            failed.append(name)
            print(f"bench {name} failed: {type(err).__name__}: {err}", flush=True)
        print(f"(bench {name}: {time.perf_counter() - start:.1f} s wall)", flush=True)
    if failed:
        print(f"\nbenchmarks that failed: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
