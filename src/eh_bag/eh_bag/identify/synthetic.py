"""Runs of a changed plant with known parameters, for the identification's tests and its benchmark
(``tests/bag/test_bag_identify.py``, ``python -m eh_bringup.bench identify``).

The plant is the paper's with issue 16's changes (mass +15 %, alpha -20 %, gamma +10 %, friction
x1.5); the run is the offline closed loop of the nominal bcsm-hinf design, as its sensors read it.
Not imported by ``eh_bag.identify`` itself: it pulls in the simulator and the controller.
"""

from __future__ import annotations

import numpy as np

from eh_bag.identify.types import RunArrays
from eh_controller.core.closed_loop import run
from eh_controller.core.registry import make_controller
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml, replace
from eh_plant_sim.core import SimulationPlant
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.sensors import Sensors, load_sensor_model
from eh_reference.core import ReferenceConfig, make_reference

CHANGES = {"mass": 1.15, "alpha": 0.8, "gamma": 1.1}
"""Factors on the paper's plant parameters."""
FRICTION_SCALE = 1.5
"""The friction levels' factor (the plant file's ``friction_scale``)."""
DURATION_S = 10.0
"""Length of a run [s] unless told."""


def changed_config() -> SimulationConfig:
    """The paper's plant with the changes."""
    config = load_simulation_config()
    plant = replace(config.plant, **{k: getattr(config.plant, k) * f for k, f in CHANGES.items()})
    return replace(
        config, plant=plant, disturbance=replace(config.disturbance, friction_scale=FRICTION_SCALE)
    )


def truth(config: SimulationConfig) -> dict[str, float]:
    """The identified quantities of ``config`` (scale factors applied), by ``eh-bag identify``'s names."""
    p, d = config.plant, config.disturbance
    return {
        "m": p.mass,
        "ks": p.spring_stiffness,
        "bd": p.viscous_damping,
        "alpha": p.alpha,
        "beta": p.beta,
        "gamma": p.gamma,
        "an": p.valve_an,
        "bn": p.valve_bn,
        "cn": p.valve_cn,
        "load_offset": d.load_offset,
        "load_amplitude": d.load_amplitude * d.load_scale,
        "load_frequency": d.load_frequency,
        "static_friction": d.static_friction * d.friction_scale,
        "coulomb_friction": d.coulomb_friction * d.friction_scale,
        "stribeck_velocity": d.stribeck_velocity,
    }


class RecordingSensors:
    """The simulator's sensor model, keeping each period's readings (what a bag would hold)."""

    def __init__(self, preset: str) -> None:
        self._sensors = Sensors(load_sensor_model(preset))
        self.rows: list[tuple[float, float, float, float]] = []

    def read(
        self, period: int, x1: float, x2: float, x3: float, x4: float
    ) -> tuple[float, float, float, float]:
        out = self._sensors.read(period, x1, x2, x3, x4)
        if period == len(self.rows):
            self.rows.append(out)
        return out


def offline_run(
    config: SimulationConfig, kind: str, sensors: str | None = None, duration: float = DURATION_S
) -> RunArrays:
    """A run of the nominal bcsm-hinf design on ``config`` tracking the reference ``kind``, as the
    sensor preset ``sensors`` reads it (None: the true states)."""
    reference_config = replace(
        load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")), kind=kind
    )
    plant = SimulationPlant(config)
    reference = make_reference(reference_config, 0.0, 0.0)
    reader = RecordingSensors(sensors) if sensors else None
    trace = run(plant, reference, make_controller("bcsm-hinf"), duration, progress=False, sensors=reader)
    if reader is None:
        return RunArrays(trace.t, trace.x1, trace.x2, trace.x3, trace.x4, trace.u)
    m = np.asarray(reader.rows)
    return RunArrays(trace.t, m[:, 0].copy(), m[:, 1].copy(), m[:, 2].copy(), m[:, 3].copy(), trace.u)
