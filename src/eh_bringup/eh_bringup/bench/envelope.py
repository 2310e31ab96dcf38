"""Benchmark: a reference too large for the cylinder, with and without the envelope (issue 29).

The Chen reference scaled so that its peak over the run is ``--scale`` (1.5) times the stroke's half
(the end stop at +-75 mm of the shipped URDF: +-112 mm), tracked by the default law
(bcsm-hinf tuned) on the simulation plant with its end stops, offline (the compiled plant, the same
envelope the controller node runs: :class:`eh_controller.core.envelope.Envelope`). Printed: the
piston's largest excursion beyond the soft limits, the time in LIMIT and its entries, the peak
speed; without the envelope, the impact speed at the end stops (the speed at each crossing of a stop
position, the largest). Asserts nothing.

Run: ``python -m eh_bringup.bench envelope [--duration S] [--scale F]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from eh_controller.core.base import Controller, ControlOutput
from eh_controller.core.envelope import Envelope, EnvelopeConfig
from eh_controller.core.registry import make_controller
from eh_msgs_py.robot_description import JointLimits
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import EndStops, SimulationConfig, SimulationPlant
from eh_reference.core import ReferenceConfig, make_reference
from eh_reference.core.measure import sample_chen


class EnvelopedController:
    """A controller behind the envelope, as the node's control step combines them (for offline loops)."""

    def __init__(self, law: Controller, envelope: Envelope) -> None:
        self.law = law
        self.envelope = envelope
        self.sample_time = law.sample_time
        self.limit_steps = 0

    def reset(self) -> None:
        """Reset the law."""
        self.law.reset()

    def hold(self) -> None:
        """Hold the law."""
        self.law.hold()

    def step(self, measurement: Measurement, reference: ReferenceSample) -> ControlOutput:
        """The envelope's decision, then the law or the LIMIT command."""
        decision = self.envelope.step(measurement, reference, self.sample_time)
        if decision.reference is None:
            self.law.hold()
            self.limit_steps += 1
            return ControlOutput(decision.u)
        if decision.reset:
            self.law.reset()
        return self.law.step(measurement, decision.reference)


def chen_scale_for(peak: float, duration: float) -> float:
    """The ``chen_scale`` [m] whose Chen reference peaks at ``peak`` [m] over ``duration`` [s]."""
    base = ReferenceConfig()
    rows = sample_chen(base, duration)
    return base.chen_scale * peak / float(np.abs(rows[:, 0]).max())


def impact_speeds(x1: np.ndarray, x2: np.ndarray, stops: EndStops) -> list[float]:
    """The piston's speed [m/s] at each arrival at an end stop (sample where it crossed the stop)."""
    speeds: list[float] = []
    for stop, sign in ((stops.upper, 1.0), (stops.lower, -1.0)):
        beyond = sign * (x1 - stop) > 0.0
        arrivals = np.flatnonzero(beyond[1:] & ~beyond[:-1]) + 1
        speeds.extend(float(abs(x2[i - 1])) for i in arrivals)
    return speeds


def run_case(scale: float, duration: float, enabled: bool, limits: JointLimits) -> dict[str, float]:
    """One run; its figures."""
    from eh_bringup.closed_loop import run  # noqa: PLC0415

    stops = EndStops(lower=limits.lower, upper=limits.upper)
    plant = SimulationPlant(SimulationConfig(), stops)
    reference = make_reference(dataclasses.replace(ReferenceConfig(), chen_scale=scale), 0.0, 0.0)
    law = make_controller("bcsm-hinf")
    u_max = float(law.config.u_max)  # type: ignore[attr-defined]
    envelope = Envelope(limits, EnvelopeConfig(enabled=enabled), u_max=u_max)
    controller = EnvelopedController(law, envelope)
    trace = run(plant, reference, controller, duration, progress=False)
    x1, x2 = trace.x1, trace.x2
    beyond = max(float(x1.max()) - limits.soft_upper, limits.soft_lower - float(x1.min()), 0.0)
    impacts = impact_speeds(x1, x2, stops)
    return {
        "beyond_soft_mm": beyond * 1e3,
        "min_mm": float(x1.min()) * 1e3,
        "max_mm": float(x1.max()) * 1e3,
        "limit_s": envelope.limit_time_s,
        "limit_entries": float(envelope.limit_entries),
        "peak_speed": float(np.abs(x2).max()),
        "impacts": float(len(impacts)),
        "impact_speed": max(impacts) if impacts else math.nan,
        "r_peak_mm": float(np.abs(trace.r).max()) * 1e3,
    }


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(prog="python -m eh_bringup.bench envelope", description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0, help="[s] simulated time (default 20)")
    parser.add_argument("--scale", type=float, default=1.5, help="reference peak / half stroke (default 1.5)")
    args = parser.parse_args(argv)
    limits = JointLimits()
    peak = args.scale * limits.upper
    scale = chen_scale_for(peak, args.duration)
    print(
        f"Chen reference scaled by {scale:.5f} m (peak {peak * 1e3:.1f} mm = {args.scale:g} x the half "
        f"stroke {limits.upper * 1e3:g} mm; soft limits {limits.soft_lower * 1e3:g} / "
        f"{limits.soft_upper * 1e3:g} mm, velocity limit {limits.velocity:g} m/s), {args.duration:g} s, "
        "bcsm-hinf tuned, plant with end stops"
    )
    print(
        "| envelope | beyond soft limit mm | x1 min / max mm | time in LIMIT s (entries) | peak speed m/s | "
        "end-stop impacts | impact speed m/s |"
    )
    print("|---|---|---|---|---|---|---|")
    for enabled in (True, False):
        f = run_case(scale, args.duration, enabled, limits)
        print(
            f"| {'on' if enabled else 'off'} | {f['beyond_soft_mm']:.3f} | "
            f"{f['min_mm']:.1f} / {f['max_mm']:.1f} | "
            f"{f['limit_s']:.3f} ({f['limit_entries']:.0f}) | {f['peak_speed']:.2f} | {f['impacts']:.0f} | "
            f"{f['impact_speed']:.2f} |"
        )


if __name__ == "__main__":
    main()
