"""Sensor gaps with a separate driver (issue 13): hold the last command for a while, or go safe at once?

    python -m eh_bringup.bench.gaps                 # 20 s per policy and gap length
    python -m eh_bringup.bench.gaps --gaps 2,5,10,20,50 --holds 2,5,10,20

Offline, deterministic: the shipped plant (``load_simulation_config``), the Chen reference, the
``driver`` law (:mod:`eh_controller.core.delay`) and a command that reaches the valve one period after
its sample, as with a driver in its own process (the driver layout's ``command_timing:
next_period``). The controller's own :class:`~eh_controller.core.watchdog.Watchdog` decides each
tick, as in the node. Every ``--every`` seconds (from 2 s on) the sensor messages stop for ``gap``
ms: no sample reaches the controller, the plant moves on. While there is no new sample the node's
fallback timer still ticks at 1 kHz (``timing: sensor``), and what a tick does is the policy:

- ``safe``: the safe command at the first missing sample (``stale_timeout_s`` below one period);
  what the node does when the stale timeout is set that short.
- ``step H``: the law steps on the newest (old) sample until it is ``H`` ms old, then the safe
  command. This is the node today (``stale_timeout_s`` = H, 10 ms in realtime.yaml, recheck off).
- ``hold H``: the last command is held (published again, the law not stepped) until the sample is
  ``H`` ms old, then the safe command.

After a gap the watchdog resumes the law at once with its integrators held (a fault shorter than
``reset_after_s``, 200 ms) or re-engages it after ``recovery_ticks``. Printed per policy and gap:
RMS and max tracking error over the run (t >= 2 s), the largest error in the 0.5 s after a gap,
and the safety side: the piston's largest travel between its last sample and the first safe
command (what the valve did unobserved; 0 for ``safe``), beside ``v_max * H``, the travel at the
plant's no-load velocity limit if the last command were full scale.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eh_controller.core.registry import load_controller_config, make_controller
from eh_controller.core.watchdog import Action, Watchdog, WatchdogConfig
from eh_msgs_py.samples import Measurement
from eh_plant_sim.core import SimulationPlant
from eh_plant_sim.core.parameters import load_simulation_config
from eh_reference.core import ReferenceConfig, make_reference

PERIOD_S = 1e-3
METRICS_START_S = 2.0
AFTER_GAP_S = 0.5
SENSORS = ("joint_states", "load_pressure", "spool")


@dataclass(frozen=True)
class Policy:
    """What a tick without a new sample does: ``safe``, ``step`` or ``hold`` for ``limit_s``."""

    kind: str
    limit_s: float = 0.0

    @property
    def label(self) -> str:
        return "safe" if self.kind == "safe" else f"{self.kind} {self.limit_s * 1e3:g} ms"


@dataclass(frozen=True)
class GapResult:
    """One run's figures [m]."""

    rms: float
    peak: float
    after_gap: float
    unobserved_travel: float
    faults: int


def run(policy: Policy, gap_s: float, duration_s: float, every_s: float, preset: str = "driver") -> GapResult:
    """One offline run of ``policy`` with sensor gaps of ``gap_s`` every ``every_s`` (see the module)."""
    config = load_simulation_config()
    plant = SimulationPlant(config)
    reference = make_reference(ReferenceConfig(), start_position=float(plant.state[0]))
    law = make_controller("bcsm-hinf", preset)
    # safe: stale at the first missing sample; step/hold: stale after limit_s (no recheck).
    stale = PERIOD_S / 2 if policy.kind == "safe" else policy.limit_s
    watchdog = Watchdog(WatchdogConfig(stale_timeout_s=stale, stale_recheck=False))
    periods = round(duration_s / PERIOD_S)
    gap_periods = round(gap_s / PERIOD_S)
    every = round(every_s / PERIOD_S)
    start = round(METRICS_START_S / PERIOD_S)
    in_gap = np.zeros(periods, dtype=bool)
    gap_ends: list[int] = []
    for first in range(start, periods - gap_periods, every):
        in_gap[first : first + gap_periods] = True
        gap_ends.append(first + gap_periods)
    errors = np.empty(periods)
    pending = 0.0  # the command on its way to the valve (applied at the next period)
    last_u = 0.0
    sample: Measurement | None = None
    last_sample_x1 = math.nan
    travel = 0.0
    unsafe_since_gap = False
    for k in range(periods):
        t = k * PERIOD_S
        x = plant.state
        r = reference.sample(t)
        errors[k] = float(x[0]) - r.r
        if not in_gap[k]:
            sample = Measurement(t, float(x[0]), float(x[1]), float(x[2]), float(x[3]))
            last_sample_x1 = float(x[0])
            unsafe_since_gap = True
        stamps = dict.fromkeys(SENSORS, None if sample is None else sample.stamp)
        stamps["reference"] = t
        fresh = sample is not None and sample.stamp == t
        if policy.kind == "hold" and not fresh and sample is not None and t - sample.stamp <= policy.limit_s:
            u = last_u  # held: the law is not stepped on an old sample
        else:
            decision = watchdog.tick(t, stamps, {})
            u = 0.0
            if decision.action is Action.STEP:
                assert sample is not None
                if decision.reset:
                    law.reset()
                out = law.step(sample, r.at(sample.stamp))
                good = out.ok and math.isfinite(out.u)
                decision = watchdog.law_result(t, good, out.reason)
                u = out.u if good else 0.0
            if decision.action is Action.SAFE:
                if decision.hold:
                    law.hold()
                if unsafe_since_gap and not fresh:
                    # The first safe command of a gap: how far the piston went unobserved.
                    travel = max(travel, abs(float(x[0]) - last_sample_x1))
                    unsafe_since_gap = False
            elif decision.action is Action.DEFER:
                u = last_u
        plant.step(pending)
        pending, last_u = u, u
    tail = errors[start:]
    after = max(
        (float(np.max(np.abs(errors[end : end + round(AFTER_GAP_S / PERIOD_S)]))) for end in gap_ends),
        default=0.0,
    )
    return GapResult(
        rms=float(np.sqrt(np.mean(tail**2))),
        peak=float(np.max(np.abs(tail))),
        after_gap=after,
        unobserved_travel=travel,
        faults=watchdog.faults_total,
    )


def no_load_velocity() -> float:
    """The piston's velocity [m/s] at full valve opening with no load: the plant run open loop at
    u = u_max until the velocity settles (the travel per second of a stuck full command)."""
    config = load_simulation_config()
    plant = SimulationPlant(config)
    u_max = float(load_controller_config("bcsm-hinf", "driver").u_max)
    top = 0.0
    for _ in range(round(0.2 / PERIOD_S)):
        plant.step(u_max)
        top = max(top, abs(float(plant.state[1])))
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table of the module docstring."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.gaps", description=(__doc__ or "").split("\n\n")[1]
    )
    parser.add_argument("--gaps", default="2,5,10,20,50", help="gap lengths [ms], comma-separated")
    parser.add_argument("--holds", default="5,10,20", help="limits H of step and hold [ms], comma-separated")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time per run [s]")
    parser.add_argument("--every", type=float, default=0.5, help="time between gaps [s]")
    args = parser.parse_args(argv)
    try:
        gaps = [float(v) * 1e-3 for v in args.gaps.split(",") if v.strip()]
        holds = [float(v) * 1e-3 for v in args.holds.split(",") if v.strip()]
    except ValueError:
        parser.error("--gaps and --holds take numbers in ms, e.g. 2,5,10")
    policies = [Policy("safe")] + [Policy(kind, h) for h in holds for kind in ("step", "hold")]
    v_max = no_load_velocity()
    print(
        f"sensor gaps every {args.every:g} s from 2 s, {args.duration:g} s runs, bcsm-hinf/driver, command "
        f"one period late; v_max {v_max * 1e3:.0f} mm/s (u_max open loop)"
    )
    print(
        f"{'policy':12s} {'gap ms':>6s} {'rms mm':>8s} {'max mm':>8s} {'after mm':>9s} "
        f"{'unobs mm':>9s} {'v_max*H mm':>10s} {'faults':>6s}"
    )
    for gap in gaps:
        for policy in policies:
            res = run(policy, gap, args.duration, args.every)
            print(
                f"{policy.label:12s} {gap * 1e3:6g} {res.rms * 1e3:8.3f} {res.peak * 1e3:8.3f} "
                f"{res.after_gap * 1e3:9.3f} {res.unobserved_travel * 1e3:9.3f} "
                f"{v_max * policy.limit_s * 1e3:10.2f} {res.faults:6d}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
