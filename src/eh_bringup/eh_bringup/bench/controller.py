"""Tracking per controller, the naive sampled law beside the 1 kHz design, and step cost (issue 3).

``python -m eh_bringup.bench.controller [--duration S] [--tune]``

Tracking table: each controller on the simulation plant (second-order
servovalve), the paper's disturbance, the Chen reference (reference.yaml),
1 kHz zero-order hold, run through the offline loop ``eh_bringup.closed_loop``
(the same path as ``eh-sim``); metrics from ``eh_bag.metrics`` over t >= 2 s.
Rows beside the proposed design: the continuous-time law (32) sampled
naively, the published gains, the observer bypassed, the baselines.

Step cost: median wall time of one ``Controller.step`` call (Python call
path the node uses), over a recorded closed-loop trajectory.

``--tune`` reruns the honest tuning of the baselines and the weight choice
of the tuned preset (a grid on compiled 20 s runs; the score is the worse of
the RMS error on the nominal plant and on four hard corners of the
robustness box, so no design is tuned onto a stability edge; candidates
whose control variation exceeds CHATTER_LIMIT on either rank last), and prints
the ranking; the presets in ``src/eh_controller/config`` hold its winners.
It also ranks the bcsm-hinf ``realtime`` preset: the same weight family,
each command held back by a random 0..4 periods (``bench.delay.BUSY``, a
live histogram of a loaded host), score the worst of the nominal plant and
the hard corners under that jitter and the nominal plant with every command
two periods late.

``--tune-driver`` ranks the weights of the ``driver`` preset (the law
designed for one period of command delay, ``eh_controller.core.delay``) by
the tuned preset's rule on runs with every command one period late and with
0, 1 or 2 periods at random (``bench.delay.ONE_JITTER``).
"""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from eh_bag.metrics import tracking_metrics
from eh_bringup.bench.delay import BUSY, ONE_JITTER
from eh_bringup.bench.robustness import perturbed
from eh_bringup.bench.stepcost import recorded_trace, step_cost
from eh_bringup.closed_loop import (
    control_variation,
    controller_arrays,
    nominal_loop,
    reference_table,
    rms_after,
    run,
    simulate,
)
from eh_controller.core.base import Controller
from eh_controller.core.bcsm import BcsmController
from eh_controller.core.model import DesignModel
from eh_controller.core.registry import make_controller
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config

HARD_CORNERS = tuple((1.2, alpha, gamma, 2.0, 2.0) for alpha in (0.7, 1.3) for gamma in (0.7, 1.3))
"""Mass, alpha, gamma, friction, load factors of the hard corners of the robustness box: heaviest mass
(lowest hydraulic resonance), most friction and load, every combination of the alpha and gamma extremes
(the flow gain gamma/alpha and the valve's effectiveness gamma both matter)."""

CHATTER_LIMIT = 0.5
"""Control variation [1/s] (mean |u[k] - u[k-1]| per second) above which a candidate counts as chattering:
a mean step of 5e-4 per period, 5 % of the peak command the reference needs."""

ROWS: tuple[tuple[str, str, str | None, dict[str, Any]], ...] = (
    ("bcsm-hinf tuned (1 kHz discrete law)", "bcsm-hinf", "tuned", {}),
    (
        "bcsm-hinf tuned, naive sampled sign (32), u0 6.5e7",
        "bcsm-hinf",
        "tuned",
        {"law.kind": "sampled-sign"},
    ),
    (
        "bcsm-hinf tuned, naive sampled sign (32), u0 2e8",
        "bcsm-hinf",
        "tuned",
        {"law.kind": "sampled-sign", "law.u0": 2e8},
    ),
    ("bcsm-hinf tuned, observer bypassed (l1 = 5000/s)", "bcsm-hinf", "tuned", {"law.observer_gain": 5000.0}),
    ("bcsm-hinf tuned, u_max 0.008 (valve authority)", "bcsm-hinf", "tuned", {"u_max": 0.008}),
    ("bcsm-hinf tuned, contraction 0.5 (slower reaching)", "bcsm-hinf", "tuned", {"law.contraction": 0.5}),
    ("bcsm-hinf realtime (the real-time preset's law)", "bcsm-hinf", "realtime", {}),
    ("bcsm-hinf paper (published gains and law)", "bcsm-hinf", "paper", {}),
    ("bcsm-hinf paper gains, 1 kHz discrete law", "bcsm-hinf", "paper", {"law.kind": "discrete"}),
    ("bcsm-ref13 tuned (baseline)", "bcsm-ref13", "tuned", {}),
    (
        "bcsm-ref13 tuned + pressure-error estimate",
        "bcsm-ref13",
        "tuned",
        {"law.pressure_observer_bandwidth": 500.0},
    ),
    (
        "bcsm-hinf tuned without pressure-error estimate",
        "bcsm-hinf",
        "tuned",
        {"law.pressure_observer_bandwidth": 0.0},
    ),
    ("pid tuned (baseline)", "pid", "tuned", {}),
)
"""(label, kind, preset, overrides) of the tracking table."""


def track(
    controller: Controller, duration: float, config: SimulationConfig | None = None
) -> dict[str, float]:
    """Metrics of one closed loop through the offline runner (the eh-sim path)."""
    plant, reference = nominal_loop(config)
    try:
        trace = run(plant, reference, controller, duration, progress=False)
    except ValueError:
        return {"rms_error_m": math.inf, "max_error_m": math.inf}
    u_max = float(getattr(getattr(controller, "config", None), "u_max", math.inf))
    return tracking_metrics(trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=u_max)


def _score(
    kind: str,
    overrides: dict[str, Any],
    references: np.ndarray,
    config: SimulationConfig,
    delays: np.ndarray | None = None,
) -> tuple[float, float, float]:
    """(nominal RMS [m], worst hard-corner RMS [m], worst control variation [1/s]) on compiled runs,
    each command ``delays`` periods late (None: none)."""
    law_id, constants, size = controller_arrays(kind, None, overrides)
    rms = []
    variation = []
    for plant in (config, *(perturbed(config, corner) for corner in HARD_CORNERS)):
        errors, commands, done = simulate(law_id, constants, size, plant, references, delays)
        rms.append(rms_after(errors, done, plant.control_period))
        variation.append(control_variation(commands, done, plant.control_period))
    return rms[0], max(rms[1:]), max(variation)


def _score_realtime(
    overrides: dict[str, Any], references: np.ndarray, config: SimulationConfig
) -> tuple[float, float, float, float]:
    """bcsm-hinf under delay: (RMS nominal busy jitter, worst corner busy jitter, nominal 2 periods late,
    worst control variation) [m, m, m, 1/s] on compiled runs."""
    nominal, corner, variation = _score(
        "bcsm-hinf", overrides, references, config, BUSY.schedule(references.shape[0])
    )
    late = np.full(references.shape[0], 2, dtype=np.int64)
    errors, _, done = simulate(*controller_arrays("bcsm-hinf", None, overrides), config, references, late)
    return nominal, corner, rms_after(errors, done, config.control_period), variation


def _hinf_weights(w1: float, w3: float, wd: float) -> dict[str, float]:
    """Riccati weights of the tuned family: block 1 ~ (w1^6, 0.1 w1^4, 0.01 w1^2), block 3 ~ (w3^4, w3^2)."""
    return {
        "block1.q01": w1**6,
        "block1.q1": 0.1 * w1**4,
        "block1.q2": 0.01 * w1**2,
        "block3.q03": w3**4,
        "block3.q3": w3**2,
        "law.pressure_observer_bandwidth": wd,
    }


def tune_realtime(duration: float) -> None:
    """Rank the bcsm-hinf weights for a real-time loop (module docstring); prints the best five."""
    config = load_simulation_config()
    references = reference_table(config, duration)
    ranked = []
    for w1, w3, wd in itertools.product(
        (150.0, 175.0, 200.0, 225.0, 250.0, 300.0), (20.0, 35.0, 50.0, 70.0), (300.0, 1000.0, 3000.0)
    ):
        nominal, corner, late, variation = _score_realtime(_hinf_weights(w1, w3, wd), references, config)
        ranked.append(
            (
                variation > CHATTER_LIMIT,
                max(nominal, corner, late),
                nominal,
                corner,
                late,
                variation,
                w1,
                w3,
                wd,
            )
        )
    ranked.sort(key=lambda row: (row[0], row[1]))
    print(
        f"\ntuning bcsm-hinf realtime: {len(ranked)} candidates, score = max(busy jitter nominal, "
        "busy jitter hard corners, 2 periods late nominal) RMS, "
        f"control variation <= {CHATTER_LIMIT:g} /s first; best five:"
    )
    for _, score, nominal, corner, late, variation, w1, w3, wd in ranked[:5]:
        print(
            f"  score {score * 1e3:8.4f} mm  jitter {nominal * 1e3:8.4f}  corners {corner * 1e3:8.4f}  "
            f"late2 {late * 1e3:8.4f}  du/s {variation:6.3f}  w1 {w1:g} w3 {w3:g} wd {wd:g}"
        )


def tune_driver(duration: float) -> None:
    """Rank the weights of the ``driver`` preset (module docstring); prints the best five."""
    config = load_simulation_config()
    references = reference_table(config, duration)
    schedules = (np.ones(references.shape[0], dtype=np.int64), ONE_JITTER.schedule(references.shape[0]))
    ranked = []
    for w1, w3, wd in itertools.product(
        (200.0, 225.0, 250.0, 275.0, 300.0), (35.0, 50.0, 70.0), (1000.0, 3000.0)
    ):
        overrides: dict[str, Any] = {**_hinf_weights(w1, w3, wd), "delay.periods": 1}
        overrides["delay.velocity_observer_bandwidth"] = 1000.0
        scores = [_score("bcsm-hinf", overrides, references, config, delays) for delays in schedules]
        nominal = max(score[0] for score in scores)
        corner = max(score[1] for score in scores)
        variation = max(score[2] for score in scores)
        ranked.append(
            (variation > CHATTER_LIMIT, max(nominal, corner), nominal, corner, variation, w1, w3, wd)
        )
    ranked.sort(key=lambda row: (row[0], row[1]))
    print(
        f"\ntuning bcsm-hinf driver (delay.periods 1): {len(ranked)} candidates, score = max(nominal, "
        "hard corners) RMS with every command 1 period late and 0-2 periods at random, "
        f"control variation <= {CHATTER_LIMIT:g} /s first; best five:"
    )
    for _, score, nominal, corner, variation, w1, w3, wd in ranked[:5]:
        print(
            f"  score {score * 1e3:8.4f} mm  nominal {nominal * 1e3:8.4f}  corners {corner * 1e3:8.4f}  "
            f"du/s {variation:6.3f}  w1 {w1:g} w3 {w3:g} wd {wd:g}"
        )


def tune(duration: float) -> None:
    """Grid searches behind the presets (see the module docstring); prints the best of each."""
    config = load_simulation_config()
    references = reference_table(config, duration)
    model = DesignModel()
    candidates: dict[str, list[dict[str, Any]]] = {"pid": [], "bcsm-ref13": [], "bcsm-hinf": []}
    for kff, kp, ki, kd in itertools.product(
        (0.006, 0.008, 0.010), (0.3, 0.6, 1.0, 1.5), (0.0, 30.0, 100.0, 300.0), (0.0, 0.001, 0.003)
    ):
        candidates["pid"].append({"kff": kff, "kp": kp, "ki": ki, "kd": kd})
    for w1, w3 in itertools.product((150.0, 250.0, 350.0, 450.0, 600.0), (100.0, 200.0, 300.0, 450.0, 600.0)):
        candidates["bcsm-ref13"].append(
            {"gains.k1": w1 * w1 - model.a21, "gains.k2": 2.0 * w1 - model.a22, "gains.K3": w3}
        )
    for w1, w3, wd in itertools.product(
        (150.0, 200.0, 250.0, 300.0, 400.0), (50.0, 100.0, 150.0, 200.0), (500.0, 1000.0, 2000.0, 3000.0)
    ):
        candidates["bcsm-hinf"].append(_hinf_weights(w1, w3, wd))
    for kind, grid in candidates.items():
        ranked = []
        for overrides in grid:
            nominal, corner, variation = _score(kind, overrides, references, config)
            # Chattering candidates rank after every smooth one.
            ranked.append(
                (variation > CHATTER_LIMIT, max(nominal, corner), nominal, corner, variation, overrides)
            )
        ranked.sort(key=lambda row: (row[0], row[1]))
        print(
            f"\ntuning {kind}: {len(grid)} candidates, score = max(nominal, hard corners) RMS, "
            f"control variation <= {CHATTER_LIMIT:g} /s first; best five:"
        )
        for _, score, nominal, corner, variation, overrides in ranked[:5]:
            shown = {key: float(f"{value:.4g}") for key, value in overrides.items()}
            print(
                f"  score {score * 1e3:8.4f} mm  nominal {nominal * 1e3:8.4f}  "
                f"corners {corner * 1e3:8.4f}  du/s {variation:6.3f}  {shown}"
            )


def main(argv: Sequence[str] | None = None) -> None:
    """Print the tracking table and the step cost (or, with --tune, the tuning ranking)."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.controller", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    parser.add_argument("--tune", action="store_true", help="rerun the tuning grids instead of the table")
    parser.add_argument(
        "--tune-driver", action="store_true", help="rank the driver preset's weights instead of the table"
    )
    args = parser.parse_args(argv)
    if args.tune_driver:
        tune_driver(args.duration)
        return
    if args.tune:
        tune(args.duration)
        tune_realtime(args.duration)
        return
    design = make_controller("bcsm-hinf")
    if isinstance(design, BcsmController) and design.block1 is not None and design.block3 is not None:
        K01, k1, k2, K03, K3 = design.gains
        print(
            f"bcsm-hinf tuned gains: m01+k01 {K01:.6g}, k1 {k1:.6g}, k2 {k2:.6g}, m03+k03 {K03:.6g}, "
            f"k3+m3 {K3:.6g}"
        )
        for name, block in (("block 1 (17)", design.block1), ("block 3 (26)", design.block3)):
            poles = ", ".join(f"{p.real:.1f}{p.imag:+.1f}j" for p in block.poles)
            print(f"  {name} closed-loop poles [1/s]: {poles}; Riccati residual {block.residual:.1e}")
    print(
        f"tracking: {args.duration:g} s Chen reference, paper disturbance, simulation plant "
        "(2nd-order valve), 1 kHz ZOH; errors over t >= 2 s"
    )
    header = f"{'controller':<52} {'rms mm':>8} {'max mm':>8} {'u_peak':>8} {'sat %':>6} {'du/s':>8}"
    print(header)
    results: dict[str, dict[str, float]] = {}
    for label, kind, preset, overrides in ROWS:
        metrics = track(make_controller(kind, preset, overrides or None), args.duration)
        results[label] = metrics
        print(
            f"{label:<52} {metrics['rms_error_m'] * 1e3:8.3f} {metrics['max_error_m'] * 1e3:8.3f} "
            f"{metrics.get('u_peak', math.nan):8.4f} "
            f"{metrics.get('saturated_fraction', math.nan) * 100:6.1f} "
            f"{metrics.get('control_variation', math.nan):8.3f}"
        )
    proposed = results[ROWS[0][0]]["rms_error_m"]
    for label in ("bcsm-ref13 tuned (baseline)", "pid tuned (baseline)"):
        print(
            f"RMS ratio {label} / bcsm-hinf tuned: "
            f"{results[label]['rms_error_m'] / proposed:.1f}x (goal >= 3x)"
        )
    print(
        f"goals: rms {proposed * 1e3:.3f} mm (<= 0.5), "
        f"max {results[ROWS[0][0]]['max_error_m'] * 1e3:.3f} mm (<= 2)"
    )
    config = load_simulation_config()
    references = reference_table(config, args.duration)
    law_id, constants, size = controller_arrays("bcsm-hinf")
    errors, _, done = simulate(law_id, constants, size, config, references)
    compiled = rms_after(errors, done, config.control_period)
    print(
        f"compiled loop (robustness sweep) vs offline runner, bcsm-hinf rms: {compiled * 1e3:.6f} mm vs "
        f"{proposed * 1e3:.6f} mm"
    )
    print("\nstep cost (median of one Controller.step over a recorded 5 s trajectory; goal <= 20 us):")
    recorded = recorded_trace()
    for kind, preset in (
        ("bcsm-hinf", "tuned"),
        ("bcsm-hinf", "paper"),
        ("bcsm-hinf", "driver"),
        ("bcsm-ref13", "tuned"),
        ("pid", "tuned"),
    ):
        cost = step_cost(make_controller(kind, preset), recorded)
        print(f"  {kind + ' ' + preset:<20} {cost * 1e6:6.2f} us")


if __name__ == "__main__":
    main()
