"""The machine's own stalls: a thread that only sleeps to period boundaries, at a priority above the stack's.

    python -m eh_bringup.bench.observer SECONDS [--period-ms 10] [--out FILE]

SCHED_FIFO 60 when permitted (the stack's loop threads run at 50, their other threads at 45), so
nothing of the stack can hold it up: a wake-up it gets late is a stall of the machine itself (the
virtual CPU not running, the kernel busy), which every thread of the stack suffers too. Every
wake-up later than ``LATE_MS`` is written as ``<steady time s> <late ms>``, and at the end one line
``observer: <wake-ups> wake-ups, worst <ms> ms late, <n> later than 10 ms`` (stdout), also when
it is stopped early by SIGTERM.
``bench.loop`` runs it beside each run: a tracking error peak in the same second as a stall the
observer saw too is the machine's, not the loop's.

The default period is 10 ms: a stall of 10 ms or more always spans a wake-up, so it is seen whole,
and the stack's SCHED_FIFO threads are preempted a hundred times a second, not a thousand. Beside
driver-layout runs (30 s, 4 rounds, the order alternated) the loop's RMS error was 0.066-0.88 mm
with it and 0.062-0.26 mm without: within this machine's run-to-run spread.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

PRIORITY = 60
LATE_MS = 3.0
PERIOD_MS = 10.0


def observe(seconds: float, out: Path | None, period_ms: float = PERIOD_MS) -> tuple[int, float, int]:
    """Sleep to boundaries ``period_ms`` apart for ``seconds``: (wake-ups, worst lateness [ms], wake-ups
    later than 10 ms)."""
    period_ns = round(period_ms * 1e6)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
    except OSError as err:
        print(f"observer: SCHED_FIFO {PRIORITY} not permitted ({err}), normal scheduling", file=sys.stderr)
    sink = out.open("w", encoding="utf-8") if out is not None else None
    boundary = time.monotonic_ns() + period_ns
    end = boundary + round(seconds * 1e9)
    wakes, worst, over_10 = 0, 0.0, 0
    stopped = []
    # SIGTERM (the bench, when its run is over) ends the loop; the figures are printed as at the end.
    previous = signal.signal(signal.SIGTERM, lambda *_: stopped.append(True))
    try:
        while boundary < end and not stopped:
            now = time.monotonic_ns()
            if now < boundary:
                time.sleep((boundary - now) * 1e-9)
            woke = time.monotonic_ns()
            late_ms = (woke - boundary) * 1e-6
            wakes += 1
            worst = max(worst, late_ms)
            over_10 += late_ms > 10.0
            if late_ms > LATE_MS and sink is not None:
                sink.write(f"{boundary * 1e-9:.6f} {late_ms:.2f}\n")
            # The next boundary after the wake-up (a stall is one late wake-up, not a burst of them).
            boundary += period_ns * max(1, (woke - boundary) // period_ns + 1)
    finally:
        signal.signal(signal.SIGTERM, previous)
        if sink is not None:
            sink.close()
    return wakes, worst, over_10


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.observer", description=(__doc__ or "").splitlines()[0]
    )
    parser.add_argument("seconds", type=float, help="how long to observe [s]")
    parser.add_argument("--period-ms", type=float, default=PERIOD_MS, help="wake-up period [ms]")
    parser.add_argument("--out", type=Path, default=None, help="file of the late wake-ups")
    args = parser.parse_args(argv)
    if args.period_ms <= 0.0:
        parser.error("--period-ms must be positive")
    wakes, worst, over_10 = observe(args.seconds, args.out, args.period_ms)
    print(f"observer: {wakes} wake-ups, worst {worst:.2f} ms late, {over_10} later than 10 ms", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
