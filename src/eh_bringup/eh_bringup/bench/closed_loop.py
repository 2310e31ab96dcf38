"""Benchmark: wall time of a 20 s offline closed loop per controller (issue 3 goal: >= 20x real time).

Each run is :func:`eh_bringup.closed_loop.run` as ``eh-sim`` does it: the
Chen reference, the five-state simulation plant with the paper disturbance,
1 kHz zero-order hold, the controller's default preset. The figures include
the reference, the controller, the plant and the loop's own bookkeeping.

Run: ``python -m eh_bringup.bench.closed_loop [--duration S]``. Prints, asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from eh_bag.metrics import tracking_metrics
from eh_bringup.closed_loop import Trace, run
from eh_bringup.offline import OPEN_LOOP, open_loop_input
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml
from eh_plant_sim.core import SimulationConfig, SimulationPlant
from eh_reference.core import ReferenceConfig, make_reference

GOAL_US_PER_PERIOD = 50.0


def one_run(kind: str, duration: float, reference_config: ReferenceConfig) -> tuple[Trace, float, float]:
    """The trace of one run, its wall time [s] and the input bound u_max [-]."""
    plant = SimulationPlant(SimulationConfig())
    reference = make_reference(reference_config, start_position=float(plant.state[0]), start_time=0.0)
    if kind == OPEN_LOOP:
        drive: object = open_loop_input
        bound = float("inf")
    else:
        from eh_controller.core.registry import make_controller  # noqa: PLC0415 - scipy only here

        controller = make_controller(kind)
        drive, bound = controller, float(controller.config.u_max)  # type: ignore[attr-defined]
    begin = time.perf_counter()
    trace = run(plant, reference, drive, duration, progress=False)  # type: ignore[arg-type]
    return trace, time.perf_counter() - begin, bound


def main(argv: list[str] | None = None) -> None:
    """Print wall time, speed against real time and cost per period for each controller kind."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.closed_loop", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--duration", type=float, default=20.0, help="simulated time per run [s] (default 20)"
    )
    args = parser.parse_args(argv)
    kinds: tuple[str, ...] = (OPEN_LOOP,)
    try:
        from eh_controller.core.registry import CONTROLLER_KINDS  # noqa: PLC0415 - the controller may be absent

        kinds = (*CONTROLLER_KINDS, OPEN_LOOP)
    except ImportError:
        pass
    reference_config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    for kind in kinds:  # warm-up: compile or load the numba caches outside the timing
        one_run(kind, 0.01, reference_config)
    print(f"{args.duration:g} s closed loop, Chen reference, paper disturbance, 1 kHz")
    print(f"{'controller':12s} {'wall s':>8s} {'x real time':>12s} {'us/period':>10s} {'rms mm':>8s}")
    for kind in kinds:
        trace, wall, bound = one_run(kind, args.duration, reference_config)
        metrics = tracking_metrics(trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=bound)
        rms = metrics["rms_error_m"]
        per_period = wall / len(trace) * 1e6
        mark = "" if per_period <= GOAL_US_PER_PERIOD else f"  (goal {GOAL_US_PER_PERIOD:g} us missed)"
        print(
            f"{kind:12s} {wall:8.2f} {args.duration / wall:12.1f} {per_period:10.1f} {rms * 1e3:8.3f}{mark}",
            flush=True,
        )


if __name__ == "__main__":
    main()
