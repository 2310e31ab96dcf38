"""The cost of one ``Controller.step`` (the Python call path the node uses) over a recorded run.

Shared by ``bench.controller``, ``bench.delay`` and ``bench.sensors``.
"""

from __future__ import annotations

import math
import statistics
import time

from eh_bringup.closed_loop import Trace, nominal_loop, run
from eh_controller.core.base import Controller
from eh_msgs_py.samples import Measurement, ReferenceSample


def recorded_trace(duration: float = 5.0) -> Trace:
    """bcsm-hinf (default preset) on the default plant and the Chen reference for ``duration`` [s]."""
    from eh_controller.core.registry import make_controller  # noqa: PLC0415 - scipy only here

    plant, reference = nominal_loop()
    return run(plant, reference, make_controller("bcsm-hinf"), duration, progress=False)


def step_cost(controller: Controller, trace: Trace, piston_velocity: bool = True) -> float:
    """Median wall time [s] of one step over the inputs of ``trace`` (x2 NaN unless ``piston_velocity``)."""
    inputs = [
        (
            Measurement(t, x1, x2 if piston_velocity else math.nan, x3, x4),
            ReferenceSample(t, r, r1, r2, r3, r4),
        )
        for t, x1, x2, x3, x4, r, r1, r2, r3, r4 in zip(
            trace.t,
            trace.x1,
            trace.x2,
            trace.x3,
            trace.x4,
            trace.r,
            trace.r_d1,
            trace.r_d2,
            trace.r_d3,
            trace.r_d4,
            strict=True,
        )
    ]
    controller.reset()
    clock = time.perf_counter_ns
    samples = []
    for measurement, ref in inputs:
        begin = clock()
        controller.step(measurement, ref)
        samples.append(clock() - begin)
    return statistics.median(samples) * 1e-9
