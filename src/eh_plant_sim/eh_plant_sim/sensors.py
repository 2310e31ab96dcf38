"""Optional sensor imperfections of the simulator: additive Gaussian noise, then quantisation.

A measured value is ``q * round((x + n) / q)`` with ``n ~ N(0, std^2)``
(``std`` = 0: no noise; ``q`` = 0: no quantisation), the usual model of an
ADC or encoder reading. Seeded, so a run with noise is still reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eh_msgs_py.params import spec, validate_fields


@dataclass(frozen=True)
class SensorModel:
    """Noise standard deviation and quantisation step of every published sensor value (SI)."""

    piston_position_noise: float = spec(0.0, unit="m", low=0.0, description="std of the x1 noise")
    piston_velocity_noise: float = spec(0.0, unit="m/s", low=0.0, description="std of the x2 noise")
    load_pressure_noise: float = spec(0.0, unit="Pa", low=0.0, description="std of the x3 noise")
    spool_position_noise: float = spec(0.0, unit="m", low=0.0, description="std of the x4 noise")
    piston_position_step: float = spec(0.0, unit="m", low=0.0, description="x1 quantisation (0: none)")
    piston_velocity_step: float = spec(0.0, unit="m/s", low=0.0, description="x2 quantisation (0: none)")
    load_pressure_step: float = spec(0.0, unit="Pa", low=0.0, description="x3 quantisation (0: none)")
    spool_position_step: float = spec(0.0, unit="m", low=0.0, description="x4 quantisation (0: none)")
    seed: int = spec(0, low=0, description="seed of the noise generator")

    def __post_init__(self) -> None:
        validate_fields(self)


class Sensors:
    """Applies a :class:`SensorModel` to the true (x1, x2, x3, x4)."""

    def __init__(self, model: SensorModel) -> None:
        self._std = np.array(
            [
                model.piston_position_noise,
                model.piston_velocity_noise,
                model.load_pressure_noise,
                model.spool_position_noise,
            ]
        )
        self._step = np.array(
            [
                model.piston_position_step,
                model.piston_velocity_step,
                model.load_pressure_step,
                model.spool_position_step,
            ]
        )
        self._rng = np.random.default_rng(model.seed)
        self._ideal = not np.any(self._std) and not np.any(self._step)

    def measure(self, x1: float, x2: float, x3: float, x4: float) -> tuple[float, float, float, float]:
        """The published readings of the true values (exactly the true values when ideal)."""
        if self._ideal:
            return x1, x2, x3, x4
        values = np.array([x1, x2, x3, x4]) + self._std * self._rng.standard_normal(4)
        out = [
            step * math.floor(value / step + 0.5) if step > 0.0 else value
            for value, step in zip(values.tolist(), self._step.tolist(), strict=True)
        ]
        return out[0], out[1], out[2], out[3]
