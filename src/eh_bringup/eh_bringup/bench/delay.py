"""Tracking against command delay: what a real-time loop's latency costs each law.

Lockstep and the offline loop apply the command computed from the sample at
t_k over [t_k, t_k+1): no delay. A real-time loop over DDS adds latency
(0.6-1.2 ms median measured by ``bench.realtime``), so this benchmark holds
each command back by 0..3 whole periods on the offline closed loop and
prints the tracking error (20 s Chen reference, paper disturbance, errors
over t >= 2 s).

The jitter table holds each command back by a random number of periods
drawn from a :class:`DelayProfile` (seeded), the plant applying the newest
command that has arrived (the compiled loop of ``bench.robustness``), for
each shipped preset: constant 0, 1, 2 periods, one period +-1 (0, 1, 2 at
random: a driver's cycle with jitter) and the real-time simulator's
``command_delay_<n>_total`` histograms of live runs (``bench.controller
--tune`` ranks the ``realtime`` preset on the busy one). The ``driver``
preset is the law designed for one period (:mod:`eh_controller.core.delay`).

In real time the reference also ticks on its own timer, so the newest
reference sample is up to a period (plus its latency) older than the
measurement. The second table feeds the law a reference sampled a random
0..``--reference-lag`` before the measurement, used as sampled or moved to
the measurement's instant (:meth:`ReferenceSample.at`, the controller's
``align_reference``), with 0 and 1 period of command delay.

Two more tables for the composed container's cycle (issue 12), where the simulator applies each
command from the sub-step it was ready in: the command landing ``s`` of the plant's 10 sub-steps into
the period it answers (the cycle measured sub-step 3 in 91 % of the periods, 4 in 8 %), and the whole
loop stalled for N ms every 0.2-0.25 s (the command held, as when the machine stalls the process:
``late_periods``), with the largest error at the stall's end and over the 0.2 s after it. Printed:
RMS, max and the RMS command change per period (``du``), which shows the chatter.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from eh_bringup.bench.stepcost import recorded_trace, step_cost
from eh_bringup.closed_loop import controller_arrays, reference_table, rms_after, run, simulate
from eh_controller.core.registry import CONTROLLER_KINDS, PRESETS, make_controller
from eh_plant_sim.core import SimulationConfig, SimulationPlant
from eh_plant_sim.core.parameters import load_simulation_config
from eh_reference.core import ReferenceConfig, make_reference

CONTROL_PERIOD_S = 1e-3
METRICS_START_S = 2.0


@dataclass(frozen=True)
class DelayProfile:
    """How many whole periods a command takes from its sample to the plant: P(0), P(1), ..."""

    name: str
    probabilities: tuple[float, ...]

    def schedule(self, periods: int, seed: int = 1) -> npt.NDArray[np.int64]:
        """Per period, the delay of its command [periods], drawn independently (seeded)."""
        weights = np.asarray(self.probabilities, dtype=float)
        rng = np.random.default_rng(seed)
        return rng.choice(weights.size, size=periods, p=weights / weights.sum()).astype(np.int64)


QUIET = DelayProfile("quiet", (0.75, 0.21, 0.02, 0.02))
"""Live, ``timing: sensor`` on a quiet host: the simulator's delay histogram 0.68-0.77 / 0.18-0.24 /
0.02-0.06 / 0.02-0.05 (0 / 1 / 2 / 3+ periods, 15 s runs of 2026-12-15)."""
BUSY = DelayProfile("busy", (0.30, 0.38, 0.17, 0.10, 0.05))
"""Live, ``timing: sensor`` on a loaded host (the bare sleep loop 92-98 % on time): 0.30 / 0.38 /
0.17 / 0.14 (3+), the 3+ share split over 3 and 4 periods."""
ONE_JITTER = DelayProfile("1+-1", (1 / 3, 1 / 3, 1 / 3))
"""One period of delay +-1: 0, 1 or 2 periods, equally likely (a driver's cycle with a period of jitter)."""
DELAY_PROFILES = (
    DelayProfile("none", (1.0,)),
    DelayProfile("1 period", (0.0, 1.0)),
    DelayProfile("2 periods", (0.0, 0.0, 1.0)),
    ONE_JITTER,
    QUIET,
    BUSY,
)


def delayed_errors(
    kind: str, delay_periods: int, duration_s: float, reference_lag: float = 0.0, align: bool = False
) -> tuple[float, float]:
    """(RMS, max) tracking error [m] with every command applied ``delay_periods`` late.

    With ``reference_lag`` > 0 the law gets the reference sampled uniformly 0..reference_lag [s]
    before the measurement (seeded), shifted back to the measurement's instant if ``align``.
    """
    plant = SimulationPlant(SimulationConfig())
    reference = make_reference(ReferenceConfig(), start_position=float(plant.state[0]))
    periods = round(duration_s / CONTROL_PERIOD_S)
    ages = np.random.default_rng(0).uniform(0.0, reference_lag, periods) if reference_lag > 0.0 else None
    delays = np.full(periods, delay_periods, dtype=np.int64)
    trace = run(plant, reference, make_controller(kind), duration_s, False, None, True, delays, ages, align)
    err = trace.error()[trace.t >= METRICS_START_S]
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))


def jitter_errors(
    kind: str,
    preset: str,
    profiles: tuple[DelayProfile, ...],
    config: SimulationConfig,
    references: npt.NDArray[np.float64],
) -> list[tuple[float, float]]:
    """(RMS, max) tracking error [m] of ``kind``/``preset`` per delay profile on ``config``'s plant and
    ``references`` (:func:`reference_table`), compiled loop, errors for t >= 2 s (inf: diverged)."""
    arrays = controller_arrays(kind, preset, {})
    result = []
    start = round(METRICS_START_S / config.control_period)
    for profile in profiles:
        errors, _, done = simulate(*arrays, config, references, profile.schedule(references.shape[0]))
        rms = rms_after(errors, done, config.control_period)
        result.append((rms, float(np.max(np.abs(errors[start:]))) if np.isfinite(rms) else rms))
    return result


def cycle_errors(preset: str, switch: int, stall_periods: int, duration_s: float) -> dict[str, float]:
    """Offline loop of bcsm-hinf/``preset``, each command landing ``switch`` sub-steps into its period,
    and, with ``stall_periods`` > 0, the loop stalled (no step, the command held) for that many periods
    every 200-250 periods from 2 s on (seeded). Figures [m, -]: rms, max, du (RMS command change per
    period), stall_end and after (largest error at the stalls' ends and within 0.2 s after them)."""
    plant = SimulationPlant(SimulationConfig())
    reference = make_reference(ReferenceConfig(), start_position=float(plant.state[0]))
    law = make_controller("bcsm-hinf", preset)
    periods = round(duration_s / CONTROL_PERIOD_S)
    start = round(METRICS_START_S / CONTROL_PERIOD_S)
    rng = np.random.default_rng(1)
    stalls: list[int] = []
    first = start
    while stall_periods and first < periods - 400:
        first += int(rng.integers(200, 250))
        stalls.append(first)
    stalled = np.zeros(periods, dtype=bool)
    for first in stalls:
        stalled[first : first + stall_periods] = True
    trace = run(plant, reference, law, duration_s, False, command_substep=switch, stalled=stalled)
    errors, commands = trace.error(), trace.u
    tail = np.abs(errors[start:])
    ends = [float(np.max(np.abs(errors[s : s + stall_periods + 1]))) for s in stalls] or [0.0]
    after = [float(np.max(np.abs(errors[s : s + stall_periods + 200]))) for s in stalls] or [0.0]
    return {
        "rms": float(np.sqrt(np.mean(tail**2))),
        "max": float(np.max(tail)),
        "du": float(np.sqrt(np.mean(np.diff(commands[start:]) ** 2))),
        "stall_end": max(ends),
        "after": max(after),
    }


def print_cycle_tables(duration_s: float, presets: tuple[str, ...] = ("tuned", "driver", "realtime")) -> None:
    """The two tables of the container's cycle (module docstring)."""
    print(f"command landing s of 10 sub-steps into its period (bcsm-hinf, {duration_s:g} s, t >= 2 s)")
    print(f"{'preset':10s} {'s':>3s} {'rms mm':>8s} {'max mm':>8s} {'du 1e-5':>8s}")
    for preset in presets:
        for switch in (0, 1, 2, 3, 4, 5, 10):
            res = cycle_errors(preset, switch, 0, duration_s)
            print(
                f"{preset:10s} {switch:3d} {res['rms'] * 1e3:8.3f} {res['max'] * 1e3:8.3f} "
                f"{res['du'] * 1e5:8.1f}"
            )
    print("loop stalled N ms every 0.2-0.25 s, the command held (command at sub-step 3)")
    print(f"{'preset':10s} {'N ms':>5s} {'rms mm':>8s} {'max mm':>8s} {'end mm':>8s} {'after mm':>9s}")
    for preset in presets[:2]:
        for stall in (5, 10, 20, 30):
            res = cycle_errors(preset, 3, stall, duration_s)
            print(
                f"{preset:10s} {stall:5d} {res['rms'] * 1e3:8.3f} {res['max'] * 1e3:8.3f} "
                f"{res['stall_end'] * 1e3:8.3f} {res['after'] * 1e3:9.3f}"
            )


def main(argv: list[str] | None = None) -> None:
    """Print RMS and max error per controller and delay."""
    parser = argparse.ArgumentParser(prog="python -m eh_bringup.bench.delay", description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time per run [s]")
    parser.add_argument("--max-delay", type=int, default=3, help="largest delay [periods]")
    parser.add_argument(
        "--reference-lag", type=float, default=1e-3, help="largest age of the reference sample [s]"
    )
    args = parser.parse_args(argv)
    print(f"command delay: {args.duration:g} s Chen reference, paper disturbance, errors over t >= 2 s")
    print(f"{'controller':12s} {'delay ms':>8s} {'rms mm':>8s} {'max mm':>8s}")
    for kind in CONTROLLER_KINDS:
        for delay in range(args.max_delay + 1):
            rms, peak = delayed_errors(kind, delay, args.duration)
            print(f"{kind:12s} {delay * CONTROL_PERIOD_S * 1e3:8.0f} {rms * 1e3:8.3f} {peak * 1e3:8.3f}")
    print("delay jitter: RMS / max mm per preset and delay profile (P(0), P(1), ... periods; compiled loop)")
    for profile in DELAY_PROFILES:
        print(f"  {profile.name:10s} {tuple(round(p, 3) for p in profile.probabilities)}")
    print(f"{'preset':22s}" + "".join(f"{p.name:>14s}" for p in DELAY_PROFILES))
    config = load_simulation_config()
    references = reference_table(config, args.duration)
    for kind in CONTROLLER_KINDS:
        for preset in PRESETS[kind]:
            values = jitter_errors(kind, preset, DELAY_PROFILES, config, references)
            cells = "".join(f"{rms * 1e3:7.3f}/{peak * 1e3:6.3f}" for rms, peak in values)
            print(f"{kind + '/' + preset:22s}" + cells)
    recorded = recorded_trace()
    costs = {
        preset: step_cost(make_controller("bcsm-hinf", preset), recorded) for preset in ("tuned", "driver")
    }
    print(
        "one controller step (median over a recorded 5 s loop): "
        + ", ".join(f"bcsm-hinf/{preset} {cost * 1e6:.1f} us" for preset, cost in costs.items())
    )
    lag_ms = args.reference_lag * 1e3
    print(f"reference sampled 0..{lag_ms:g} ms before the measurement: as sampled vs aligned (bcsm-hinf)")
    print(f"{'reference':12s} {'delay ms':>8s} {'rms mm':>8s} {'max mm':>8s}")
    for delay in (0, 1):
        for label, align in (("as sampled", False), ("aligned", True)):
            rms, peak = delayed_errors("bcsm-hinf", delay, args.duration, args.reference_lag, align)
            print(f"{label:12s} {delay * CONTROL_PERIOD_S * 1e3:8.0f} {rms * 1e3:8.3f} {peak * 1e3:8.3f}")
    print_cycle_tables(args.duration)


if __name__ == "__main__":
    main()
