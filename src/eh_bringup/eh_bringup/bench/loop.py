"""What a user gets from ``eh-bringup run``: tracking, faults and CPU per layout (printed only).

    python -m eh_bringup.bench.loop [--duration 60] [--rounds 3] [--variants default,default-hog,...]
    python -m eh_bringup.bench.loop --lockstep-only

Real time, side by side in one run, each variant for ``--duration`` wall
seconds per round, the rounds alternating the variants:

- ``default``: ``eh-bringup run --mode realtime`` exactly as a new user runs
  it (recorded; reference, controller and simulator composed in the
  container's ordered cycle, the recorder in the container too);
- ``processes``: the same with ``--layout processes`` (every node a process
  of its own, today's layout before the container; the plant elsewhere, so
  the ``driver`` law);
- ``driver``: ``--layout driver`` (reference and controller in the
  container, the simulator in its own process as the stand-in hardware
  driver: read-update-write, each command acting from the next period);
- ``...-tuned`` / ``...-realtime`` / ``...-driver``: the variant with that
  bcsm-hinf preset instead of the layout's default;
- ``...-ref100``: the reference topic at 100 Hz instead of the control rate
  (the controller still gets the reference every period: in the container
  it samples the reference node directly; only the recorder and other
  listeners get fewer messages);
- ``...-nolat``: without the CPU latency request of the preset
  (``cpu_latency_us: -1`` on controller and simulator: the idle CPUs halt,
  and a wake-up from a halted vCPU of this VM is late by up to a few ms);
- ``...-nostall``: the controller's watchdog counting its own stalls in the
  sensors' age (``own_stall_after_s: 0``, as before 2026-12-15 evening): a
  machine stall that froze the controller and the driver together is then a
  stale-sample fault;
- ``...-recproc``: the recorder in a process of its own beside the
  container, as before 2026-12-18 (the default hosts it in the container
  when that runs the simulator);
- ``...-hog``: the variant while the bench keeps one core busy (a CPU hog
  process it starts before and stops after the run).

Per run, over t >= 2 s after the first tick: tracking RMS and max error
(the controller's per-tick log, the ``eh-sim`` definition), watchdog faults
per minute (``faults_total``), safe-command ticks, periods the container's
cycle caught up late, the CPU of all processes of the run (cores), and the
machine's own stalls over the run (``bench.observer``: a SCHED_FIFO 60 thread
that only sleeps to 10 ms boundaries, beside the stack; its worst wake-up and
how many were later than 10 ms).
Per variant: median and worst over the rounds.

``--lockstep`` (default; ``--no-lockstep`` skips it): the lockstep loop's throughput, composed and separate
processes, the simulator's own count since its first step (steady state)
and the run's wall time with start-up.

Goals (issues 12, 13; 60 s runs): default RMS <= 0.1 mm, max <= 1 mm, no
watchdog fault, <= 0.6 core with the recorder; default-hog RMS <= 0.3 mm,
<= 5 faults/min; driver RMS <= 0.25 mm, max <= 2 mm, <= 1 fault/min;
driver-hog RMS <= 0.5 mm, <= 5 faults/min; lockstep >= 3x real time.
Nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, RunResult, log_metrics, run_stack
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.runtime.environment import lease_domain

LAYOUT_OF = {"default": "composed", "processes": "processes", "driver": "driver"}
PRESETS = ("tuned", "realtime", "driver")
DEFAULT_VARIANTS = "default,default-hog,processes,driver,driver-hog"


@dataclass(frozen=True)
class Variant:
    """One column of the table: a layout, optionally another preset, optionally a CPU hog."""

    name: str
    layout: str
    preset: str | None
    hog: bool
    reference_hz: float | None = None
    """``-ref<N>``: the reference topic published at N Hz (``reference_node.rate_hz``)."""
    hold_latency: bool = True
    """``-nolat``: no CPU latency request (``cpu_latency_us: -1``), the idle CPUs halt as the system says."""
    own_stalls: bool = True
    """``-nostall``: False, the watchdog counts the controller's own stalls (``own_stall_after_s: 0``)."""
    recorder_process: bool = False
    """``-recproc``: the recorder in a process of its own beside the container (the default before
    2026-12-18) instead of in it."""


def parse_variant(name: str) -> Variant:
    """``default``, ``driver-hog``, ``default-tuned-hog``, ``default-ref100``, ``default-nolat``, ...;
    ValueError naming a bad one. After the layout: an optional preset, an optional ``ref<N>``, an
    optional ``nostall``, an optional ``nolat``, an optional ``recproc``, an optional ``hog``."""
    parts = name.split("-")
    base, rest = parts[0], parts[1:]
    if base not in LAYOUT_OF:
        raise ValueError(f"variant {name!r}: starts with one of {', '.join(LAYOUT_OF)}")
    flags: dict[str, bool] = {}
    for suffix in ("hog", "recproc", "nolat", "nostall"):  # from the end of the name
        flags[suffix] = bool(rest) and rest[-1] == suffix
        rest = rest[:-1] if flags[suffix] else rest
    reference_hz = None
    if rest and re.fullmatch(r"ref[0-9]+", rest[-1]):
        reference_hz = float(rest.pop()[3:])
    preset = rest[0] if rest else None
    if len(rest) > 1 or (preset is not None and preset not in PRESETS):
        raise ValueError(
            f"variant {name!r}: optional preset one of {', '.join(PRESETS)}, then 'ref<Hz>', 'nostall', "
            "'nolat', 'recproc', 'hog'"
        )
    return Variant(
        name,
        LAYOUT_OF[base],
        preset,
        flags["hog"],
        reference_hz,
        not flags["nolat"],
        not flags["nostall"],
        flags["recproc"],
    )


def _hog() -> subprocess.Popen[bytes]:
    """One busy core: a Python process spinning until the bench stops it."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def _observer(seconds: float) -> subprocess.Popen[str]:
    """The machine-stall observer (:mod:`eh_bringup.bench.observer`) for ``seconds``."""
    argv = [sys.executable, "-m", "eh_bringup.bench.observer", f"{seconds:g}"]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)


def _observed(observer: subprocess.Popen[str]) -> dict[str, float]:
    """The observer's figures: its worst wake-up [ms] and the count later than 10 ms (NaN: none)."""
    observer.terminate()  # it prints its figures and ends
    try:
        output, _ = observer.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        observer.kill()
        output, _ = observer.communicate()
    found = re.search(r"worst ([0-9.]+) ms late, ([0-9]+) later than 10 ms", output or "")
    if found is None:
        return {"stall_max_ms": math.nan, "stalls_10ms": math.nan}
    return {"stall_max_ms": float(found.group(1)), "stalls_10ms": float(found.group(2))}


def node_params(variant: Variant) -> dict[str, dict[str, Any]]:
    """The run's parameters beyond the preset: the reference rate, the CPU latency request, the
    watchdog's own-stall rule."""
    params: dict[str, dict[str, Any]] = {}
    if variant.reference_hz:
        params[REFERENCE.name] = {"rate_hz": variant.reference_hz}
    if not variant.hold_latency:
        for node in (CONTROLLER, SIMULATOR):
            params.setdefault(node.name, {})["cpu_latency_us"] = -1
    if not variant.own_stalls:
        params.setdefault(CONTROLLER.name, {})["own_stall_after_s"] = 0.0
    return params


def run_variant(variant: Variant, duration: float, domain: int) -> dict[str, float]:
    """One real-time run of ``variant``; its figures, with the observer's over the run."""
    with tempfile.TemporaryDirectory(prefix=f"bench-loop-{variant.name}-") as tmp:
        run_dir = Path(tmp)
        hog = _hog() if variant.hog else None
        # Over the start-up too; stopped when the run is over (or ends by itself at worst).
        observer = _observer(duration + 120.0)
        try:
            result = run_stack(
                RunOptions(
                    mode="realtime",
                    duration=duration,
                    record=True,
                    run_dir=run_dir,
                    bag_dir=run_dir / "bag",
                    progress=False,
                    domain_id=domain,
                    layout=variant.layout,
                    preset=variant.preset,
                    node_params=node_params(variant),
                    recorder_process=variant.recorder_process,
                )
            )
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
            observed = _observed(observer)
        return {**figures(result, duration), **observed}


def figures(result: RunResult, duration: float) -> dict[str, float]:
    """Tracking, faults, late periods and CPU of one finished run."""
    controller = result.statuses.get(diag.CONTROLLER_STATUS)
    plant = result.statuses.get(diag.PLANT_STATUS)
    u_max = (controller.number("u_max") if controller else None) or math.inf
    try:
        metrics = log_metrics(result.controller_log, u_max)
    except (OSError, ValueError):
        metrics = {"rms_error_m": math.nan, "max_error_m": math.nan}
    faults = (controller.number("faults_total") if controller else None) or 0.0
    cpu = sum(c for c in result.cpu_seconds.values() if math.isfinite(c))
    delays = [(plant.number(k) if plant else None) or 0.0 for k in diag.COMMAND_DELAY_KEYS]
    applied = sum(delays) or math.nan
    return {
        "delay_0_pct": 100.0 * delays[0] / applied,
        "delay_1_pct": 100.0 * delays[1] / applied,
        "delay_2plus_pct": 100.0 * sum(delays[2:]) / applied,
        "rms_mm": 1e3 * metrics["rms_error_m"],
        "max_mm": 1e3 * metrics["max_error_m"],
        "faults_per_min": faults * 60.0 / duration,
        "safe_ticks": (controller.number(diag.KEY_SAFE_TICKS_TOTAL) if controller else None) or 0.0,
        "late_periods": (plant.number("late_periods_total") if plant else None) or 0.0,
        "cores": cpu / result.wall_time if result.wall_time > 0 else math.nan,
        "completed": float(result.completed),
    }


COLUMNS = (
    "rms_mm",
    "max_mm",
    "faults_per_min",
    "safe_ticks",
    "late_periods",
    "delay_0_pct",
    "delay_1_pct",
    "delay_2plus_pct",
    "cores",
    "stall_max_ms",
    "stalls_10ms",
)
"""Per run; stall_max_ms / stalls_10ms: the machine's own stalls over the run, the worst wake-up of a
SCHED_FIFO 60 thread that only sleeps to 10 ms boundaries (:mod:`eh_bringup.bench.observer`) and how
many were later than 10 ms; delay_n_pct: the share of periods whose applied command answered the
sample n periods before (the simulator's count), so 0 is the cycle's (lockstep's) timing and 1 a
read-update-write driver's."""


def _table(results: dict[str, list[dict[str, float]]]) -> str:
    lines = [
        "| variant | runs | " + " | ".join(f"{c} median / worst" for c in COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for name, runs in results.items():
        cells = []
        for column in COLUMNS:
            values = [r[column] for r in runs if math.isfinite(r[column])]
            if not values:
                cells.append("-")
                continue
            worst = min(values) if column == "delay_0_pct" else max(values)
            cells.append(f"{statistics.median(values):.3g} / {worst:.3g}")
        lines.append(f"| {name} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def lockstep(duration: float, domain: int) -> None:
    """Lockstep throughput, composed against separate processes (recorded, as ``make demo``)."""
    print(f"lockstep, {duration:g} s of sim time, recorded:")
    for layout in ("composed", "processes"):
        with tempfile.TemporaryDirectory(prefix=f"bench-lockstep-{layout}-") as tmp:
            result = run_stack(
                RunOptions(
                    mode="lockstep",
                    duration=duration,
                    record=True,
                    run_dir=Path(tmp),
                    bag_dir=Path(tmp) / "bag",
                    progress=False,
                    domain_id=domain,
                    layout=layout,
                )
            )
            plant = result.statuses.get(diag.PLANT_STATUS)
            steady = plant.number("sim_seconds_per_wall_second") if plant else None
            if layout == "composed":
                # The container's own count of its cycle (its last /diagnostics may not reach the monitor).
                found = re.search(r"\(([0-9.]+)x real time\)", (Path(tmp) / "container.log").read_text())
                steady = float(found.group(1)) if found else steady
            cpu = sum(c for c in result.cpu_seconds.values() if math.isfinite(c))
            print(
                f"  {layout:10s} steady state {steady or math.nan:.2f}x real time, "
                f"{duration / result.wall_time:.2f}x with start-up ({result.wall_time:.1f} s wall), "
                f"{cpu / result.wall_time:.2f} cores, completed={result.completed}",
                flush=True,
            )


def main(argv: list[str] | None = None) -> None:
    """Command line; prints the table."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.loop", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--duration", type=float, default=60.0, help="[s] wall time per real-time run")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of all variants (alternating)")
    parser.add_argument(
        "--variants", default=DEFAULT_VARIANTS, help=f"comma-separated (default {DEFAULT_VARIANTS})"
    )
    parser.add_argument(
        "--lockstep",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also the lockstep throughput (10 s runs; default on, so that `make bench` prints it)",
    )
    parser.add_argument("--lockstep-only", action="store_true", help="only the lockstep throughput")
    args = parser.parse_args(argv)
    try:
        variants = [parse_variant(v.strip()) for v in args.variants.split(",") if v.strip()]
    except ValueError as err:
        parser.error(str(err))
    with lease_domain() as lease:
        if args.lockstep or args.lockstep_only:
            lockstep(10.0, lease.domain_id)
        if args.lockstep_only:
            return
        results: dict[str, list[dict[str, float]]] = {v.name: [] for v in variants}
        for round_index in range(args.rounds):
            for variant in variants:
                figures_ = run_variant(variant, args.duration, lease.domain_id)
                results[variant.name].append(figures_)
                shown = ", ".join(f"{k} {figures_[k]:.3g}" for k in COLUMNS)
                print(f"round {round_index + 1} {variant.name}: {shown}", flush=True)
    print(f"\nreal time, {args.duration:g} s per run, {args.rounds} rounds (t >= 2 s):")
    print(_table(results))


if __name__ == "__main__":
    main()
