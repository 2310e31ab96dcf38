"""1 kHz real-time loop: ticks on time, period jitter, sensor-to-command latency, CPU (printed only).

    python -m eh_bringup.bench.realtime [--duration 30] [--variants bare,busy,naive,...]

Side by side in one run, each for ``--duration`` seconds:

- ``bare``: a bare Python loop sleeping to absolute deadlines (the floor of
  this machine for a Python process);
- ``busy``: the same with the last 0.2 ms busy-waited;
- ``bare-fifo``: ``busy`` under SCHED_FIFO priority 50 (when permitted);
- ``naive``: an rclpy 1 kHz timer alone, SingleThreadedExecutor, ROS clock,
  GC untouched (what a first node does);
- ``loop-*``: the whole three-process loop in real time (simulator,
  reference, controller), controller variants: ``loop-single`` (rclpy timer,
  SingleThreadedExecutor, GC on), ``loop-events`` (timer, EventsExecutor,
  gc.freeze), ``loop-deadline`` (own deadline loop with a 0.2 ms busy tail,
  EventsExecutor, gc.freeze), ``loop-unaligned`` (as
  loop-deadline, the law fed the newest reference as sampled instead of
  shifted to the measurement's stamp: ``align_reference``), ``loop-nobusy``
  (as loop-deadline without the busy tail: ``busy_tail_s`` 0),
  ``loop-blocking`` and ``loop-fifo-blocking`` (as loop-deadline and
  loop-fifo, waiting between deadlines blocked in the executor instead of
  sleeping and polling: ``poll_period_s`` 0),
  ``loop-deadline-norecheck`` and ``loop-sensor-norecheck`` (as loop-deadline
  and loop-sensor, a stale sample sending the safe command at once:
  ``stale_recheck`` off),
  ``loop-sensor`` (a control step on each complete new sensor sample, the
  timer filling in when they stop: ``timing: sensor``), ``loop-sensor-fifo``
  (the same under SCHED_FIFO 50; ``timing: sensor`` is the real-time
  preset), ``loop-sensor-tuned`` (as loop-sensor with the lockstep law,
  bcsm-hinf ``tuned``, instead of the preset's ``realtime``),
  ``loop-sensor-fifo-tuned`` (both), ``loop-fifo`` (as
  loop-deadline plus SCHED_FIFO priority 50 when permitted),
  ``loop-pinned`` (as loop-deadline, the controller's threads on CPU 1, the
  simulator's and the reference's on CPU 0: ``cpus``), ``loop-pinned-fifo``
  (both).

Per variant: fraction of the 1 ms slots that got a tick within 0.5 ms of
schedule (missing ticks count as late), period jitter |dt - 1 ms| p50/p99/max,
sensor-to-command latency p50/p99 (the controller's /diagnostics windows:
median of p50, max of p99), CPU of the ticking process and, for the loops,
of all three processes, the share of ticks after engagement that sent the
safe command (watchdog), and the tracking RMS. Goal (issue 4):
>= 99.9 % on time and p99 jitter within 1.5x the bare loop. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, log_metrics, run_stack
from eh_msgs_py import diagnostics as diag
from eh_msgs_py.runtime.environment import lease_domain


@dataclass(frozen=True)
class RunFigures:
    """What one variant run gives: tick times [s] and, for the ROS loops, latency, CPU, tracking."""

    ticks: FloatArray
    latency_p50: float = math.nan
    latency_p99: float = math.nan
    cpu: float = math.nan
    rms: float = math.nan
    safe: float = math.nan
    loop_cpu: float = math.nan
    fresh: float = math.nan
    prompt: float = math.nan
    saturated: float = math.nan


PERIOD = 1e-3
ON_TIME = 0.5e-3
FloatArray = npt.NDArray[np.float64]

_DEADLINE: dict[str, object] = {"timing": "loop", "executor": "events", "gc_mode": "freeze"}
_SENSOR: dict[str, object] = {"timing": "sensor", "executor": "events", "gc_mode": "freeze"}
_PINNED: dict[str, dict[str, object]] = {SIMULATOR.name: {"cpus": "0"}, REFERENCE.name: {"cpus": "0"}}
LOOP_VARIANTS: dict[str, dict[str, dict[str, object]]] = {
    "loop-single": {CONTROLLER.name: {"timing": "timer", "executor": "single", "gc_mode": "default"}},
    "loop-events": {CONTROLLER.name: {"timing": "timer", "executor": "events", "gc_mode": "freeze"}},
    "loop-deadline": {CONTROLLER.name: dict(_DEADLINE)},
    "loop-unaligned": {CONTROLLER.name: {**_DEADLINE, "align_reference": False}},
    "loop-nobusy": {CONTROLLER.name: {**_DEADLINE, "busy_tail_s": 0.0}},
    "loop-deadline-norecheck": {CONTROLLER.name: {**_DEADLINE, "stale_recheck": False}},
    "loop-fifo": {CONTROLLER.name: {**_DEADLINE, "fifo_priority": 50}},
    "loop-fifo-blocking": {CONTROLLER.name: {**_DEADLINE, "fifo_priority": 50, "poll_period_s": 0.0}},
    "loop-blocking": {CONTROLLER.name: {**_DEADLINE, "poll_period_s": 0.0}},
    "loop-sensor": {CONTROLLER.name: dict(_SENSOR)},
    "loop-sensor-norecheck": {CONTROLLER.name: {**_SENSOR, "stale_recheck": False}},
    "loop-sensor-tuned": {CONTROLLER.name: {**_SENSOR, "controller_preset": "tuned"}},
    "loop-sensor-fifo": {CONTROLLER.name: {**_SENSOR, "fifo_priority": 50}},
    "loop-sensor-fifo-tuned": {
        CONTROLLER.name: {**_SENSOR, "fifo_priority": 50, "controller_preset": "tuned"}
    },
    "loop-pinned": {CONTROLLER.name: {**_DEADLINE, "cpus": "1"}, **_PINNED},
    "loop-pinned-fifo": {CONTROLLER.name: {**_DEADLINE, "cpus": "1", "fifo_priority": 50}, **_PINNED},
}
"""Per variant, the parameters of each node over the real-time preset."""
VARIANTS = ("bare", "busy", "bare-fifo", "naive", *LOOP_VARIANTS)


def tick_figures(ticks: FloatArray) -> dict[str, float]:
    """On-time fraction and jitter of tick start times [s] (steady clock)."""
    if ticks.size < 3:
        return {
            "on_time": math.nan,
            "p50": math.nan,
            "p99": math.nan,
            "max": math.nan,
            "ticks": float(ticks.size),
        }
    offset = ticks - ticks[0]
    slots = np.rint(offset / PERIOD).astype(np.int64)
    on_time = np.abs(offset - slots * PERIOD) <= ON_TIME
    expected = int(slots[-1]) + 1
    good_slots = np.unique(slots[on_time]).size
    jitter = np.abs(np.diff(ticks) - PERIOD)
    return {
        "on_time": good_slots / expected,
        "p50": float(np.percentile(jitter, 50)),
        "p99": float(np.percentile(jitter, 99)),
        "max": float(jitter.max()),
        "ticks": float(ticks.size),
    }


def _cpu() -> float:
    times = os.times()
    return times.user + times.system


def bare_loop(duration: float, busy_tail: float = 0.0) -> tuple[FloatArray, float]:
    """Tick times of a sleep-to-deadline loop, and its CPU fraction."""
    n = round(duration / PERIOD)
    ticks = np.empty(n)
    cpu0 = _cpu()
    start = time.monotonic() + PERIOD
    for k in range(n):
        deadline = start + k * PERIOD
        remaining = deadline - busy_tail - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
        while (now := time.monotonic()) < deadline:
            pass
        ticks[k] = now
    return ticks, (_cpu() - cpu0) / duration


def naive_timer(duration: float) -> tuple[FloatArray, float]:
    """Tick times of a lone rclpy 1 kHz timer on the default executor and clock."""
    import rclpy  # noqa: PLC0415 - only this variant needs ROS in-process
    from rclpy.context import Context  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ticks: list[float] = []
    with lease_domain() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("naive_timer", context=context)
        node.create_timer(PERIOD, lambda: ticks.append(time.monotonic()))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        cpu0 = _cpu()
        end = time.monotonic() + duration
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        cpu = (_cpu() - cpu0) / duration
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return np.asarray(ticks), cpu


def full_loop(duration: float, node_params: dict[str, dict[str, object]]) -> RunFigures:
    """Ticks, latency p50/p99 [s], controller CPU fraction and tracking RMS [m] of the real-time loop."""
    with tempfile.TemporaryDirectory(prefix="eh_bench_rt_") as tmp:
        result = run_stack(
            RunOptions(
                mode="realtime",
                duration=duration,
                record=False,
                run_dir=Path(tmp),
                progress=False,
                node_params={name: dict(params) for name, params in node_params.items()},
            )
        )
        data = np.genfromtxt(result.controller_log, delimiter=",", names=True)
        last = result.statuses.get(diag.CONTROLLER_STATUS)
        u_max = (last.number("u_max") if last is not None else None) or math.inf
        metrics = log_metrics(result.controller_log, u_max)
        rms = float(metrics.get("rms_error_m", math.nan))
        saturated = float(metrics.get("saturated_fraction", math.nan))
        ok = np.flatnonzero(data["ok"] > 0)
        first = int(ok[0]) if ok.size else 0
        ticks = np.asarray(data["t"][first:], dtype=float)
        safe = float(np.mean(data["ok"][first:] <= 0)) if ok.size else math.nan
        age = data["t"][first:] - data["stamp"][first:]
        fresh = float(np.mean(age[data["ok"][first:] > 0] < PERIOD)) if ok.size else math.nan
        fifo_note = ""
        log = (Path(tmp) / "controller_node.log").read_text(encoding="utf-8", errors="replace")
        if "not permitted" in log:
            fifo_note = " (SCHED_FIFO not permitted)"
        if fifo_note:
            print(f"    note{fifo_note}")
    windows = [s for s in result.controller_history if s.number(diag.KEY_LATENCY_P50) is not None]
    p50 = float(np.median([s.number(diag.KEY_LATENCY_P50) for s in windows])) if windows else math.nan
    p99 = float(max(s.number(diag.KEY_LATENCY_P99) or 0.0 for s in windows)) if windows else math.nan
    wall = max(result.wall_time, 1e-9)
    cpu = result.cpu_seconds.get(CONTROLLER.name, math.nan) / wall
    nodes = (CONTROLLER, SIMULATOR, REFERENCE)
    loop_cpu = sum(result.cpu_seconds.get(n.name, math.nan) for n in nodes) / wall
    plant = result.statuses.get(diag.PLANT_STATUS)
    delays = [plant.number(key) if plant is not None else None for key in diag.COMMAND_DELAY_KEYS]
    total = sum(d or 0.0 for d in delays)
    prompt = (delays[0] or 0.0) / total if None not in delays and total > 0 else math.nan
    return RunFigures(ticks, p50, p99, cpu, rms, safe, loop_cpu, fresh, prompt, saturated)


def main(argv: list[str] | None = None) -> None:
    """Run the variants (``--repeats`` times, alternating) and print one line per run, then medians."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.realtime", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=30.0, help="seconds per variant (default 30)")
    parser.add_argument(
        "--variants", default=",".join(VARIANTS), help=f"comma-separated subset of {VARIANTS}"
    )
    parser.add_argument(
        "--repeats", type=int, default=1, help="run the variants N times, alternating; medians at the end"
    )
    args = parser.parse_args(argv)
    chosen = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in chosen if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variant {unknown[0]!r}")
    runners: dict[str, Callable[[], RunFigures]] = {
        "bare": lambda: _pad(bare_loop(args.duration)),
        "busy": lambda: _pad(bare_loop(args.duration, busy_tail=2e-4)),
        "bare-fifo": lambda: _pad(_with_fifo(lambda: bare_loop(args.duration, busy_tail=2e-4))),
        "naive": lambda: _pad(naive_timer(args.duration)),
    }
    for name, params in LOOP_VARIANTS.items():
        runners[name] = _loop_runner(args.duration, params)
    print(
        f"1 kHz loop, {args.duration:g} s per variant, {max(1, args.repeats)} round(s), "
        f"load average {os.getloadavg()[0]:.1f} at start"
    )
    header = f"{'variant':22s} {'ticks':>7s} {'on time':>8s} {'jit p50':>8s} {'jit p99':>8s} {'jit max':>8s}"
    print(
        header
        + f" {'lat p50':>8s} {'lat p99':>8s} {'CPU':>6s} {'loopCPU':>7s}"
        + f" {'safe':>6s} {'fresh':>6s} {'prompt':>6s} {'sat':>6s} {'RMS':>9s}"
    )
    rows: dict[str, list[dict[str, float]]] = {name: [] for name in chosen}
    for _ in range(max(1, args.repeats)):
        bare_p99 = math.nan
        for name in chosen:
            run = runners[name]()
            f = tick_figures(run.ticks)
            if name == "bare":
                bare_p99 = f["p99"]
            ratio = f["p99"] / bare_p99 if math.isfinite(bare_p99) and bare_p99 > 0 else math.nan
            row = {**f, "lat50": run.latency_p50, "lat99": run.latency_p99, "cpu": run.cpu}
            row.update(loop_cpu=run.loop_cpu, safe=run.safe, fresh=run.fresh, prompt=run.prompt)
            row.update(saturated=run.saturated, rms=run.rms, ratio=ratio)
            rows[name].append(row)
            _print_row(name, row)
    if args.repeats > 1:
        print(f"medians over {args.repeats} rounds (p99 ratio: to the bare loop of the same round):")
        for name, runs in rows.items():
            _print_row(name, {key: statistics.median(r[key] for r in runs) for key in runs[0]})
    print("jitter = |tick interval - 1 ms|; on time = 1 ms slots with a tick within 0.5 ms of schedule;")
    print(
        "latency = newest sensor arrival to command publication (controller /diagnostics); CPU 100 % = 1 core"
    )
    print("loopCPU = controller + simulator + reference; safe = ticks after engagement on the safe command;")
    print("fresh = law ticks whose joint_states sample was less than a period old;")
    print("prompt = simulator periods integrated with the command answering the sample at their start")
    print("(no delay); loops from the controller's first tick that ran the law")
    print("sat = law ticks with |u| at u_max (a saturated limit cycle when the law cannot take the delay);")
    print("RMS = tracking error of the real-time run from the controller's log (t >= 2 s)")


def _print_row(name: str, f: dict[str, float]) -> None:
    print(
        f"{name:22s} {f['ticks']:7.0f} {f['on_time'] * 100:7.2f}% {f['p50'] * 1e3:6.3f}ms "
        f"{f['p99'] * 1e3:6.3f}ms {f['max'] * 1e3:6.2f}ms "
        f"{f['lat50'] * 1e3:6.3f}ms {f['lat99'] * 1e3:6.3f}ms "
        f"{f['cpu'] * 100:5.0f}% {f['loop_cpu'] * 100:6.0f}% "
        f"{f['safe'] * 100:5.1f}% {f['fresh'] * 100:5.1f}% {f['prompt'] * 100:5.1f}% "
        f"{f['saturated'] * 100:5.1f}% "
        f"{f['rms'] * 1e3:6.3f}mm  (p99 jitter {f['ratio']:.2f}x bare)",
        flush=True,
    )


def _with_fifo(run: Callable[[], tuple[FloatArray, float]]) -> tuple[FloatArray, float]:
    """Run with SCHED_FIFO priority 50 when permitted (then back to normal scheduling)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
    except PermissionError:
        print("    note: SCHED_FIFO not permitted, bare-fifo runs with normal scheduling")
        return run()
    try:
        return run()
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _loop_runner(duration: float, params: dict[str, dict[str, object]]) -> Callable[[], RunFigures]:
    return lambda: full_loop(duration, params)


def _pad(result: tuple[FloatArray, float]) -> RunFigures:
    ticks, cpu = result
    return RunFigures(ticks, cpu=cpu)


if __name__ == "__main__":
    main()
