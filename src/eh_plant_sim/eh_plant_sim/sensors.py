"""Sensor imperfections of the simulated rig: additive Gaussian noise, then quantisation.

A measured value is ``q * round((x + n) / q)`` with ``n ~ N(0, std^2)``
(``std`` = 0: no noise; ``q`` = 0: no quantisation), the usual model of an
ADC or encoder reading. Seeded, so a run with noise is still reproducible.

This is the one implementation of the sensor model: the simulator node and
the offline loop (``eh-sim --sensors``) both call :meth:`Sensors.read`, once
per control period k, so they see the same readings. Each period draws
four standard normals (x1..x4, also when a value is not published), in that
order from one ``numpy.random.Generator(PCG64(seed))``; a second read of
the same period (the lockstep simulator re-sends a sample while its peers
discover) returns the same readings.

Presets (``config/sensors_<name>.yaml``, :data:`SENSOR_PRESETS`): ``ideal``
(exact values), ``rig`` (datasheet-typical figures of a magnetostrictive
position sensor, two pressure transducers and a spool LVDT) and ``poor``
(a cheap, noisy rig); the figures and their sources are in
docs/controller.md, "Sensors and estimation".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from numba import njit

from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, load_yaml, spec, validate_fields

SENSOR_PRESETS = ("ideal", "rig", "poor")
"""The shipped sensor presets: ``config/sensors_<name>.yaml``."""

FloatArray = npt.NDArray[np.float64]


@njit(cache=True)
def quantise(value: float, step: float) -> float:
    """The reading of ``value`` on a grid of ``step`` (0: no grid): step floor(value / step + 1/2)."""
    return step * math.floor(value / step + 0.5) if step > 0.0 else value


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

    @property
    def load_pressure_variance(self) -> float:
        """Variance of the x3 reading's error [Pa^2], noise std^2 + step^2 / 12 (FluidPressure.variance)."""
        return self.load_pressure_noise**2 + self.load_pressure_step**2 / 12.0


def sensor_preset_file(name: str) -> Path:
    """The YAML file of a shipped preset (one of :data:`SENSOR_PRESETS`)."""
    if name not in SENSOR_PRESETS:
        raise ParameterError(f"sensors: unknown preset {name!r}; accepted one of {', '.join(SENSOR_PRESETS)}")
    return config_file("eh_plant_sim", f"sensors_{name}.yaml")


def load_sensor_model(preset: str | Path) -> SensorModel:
    """A :class:`SensorModel` from a preset name (``rig``) or a YAML file of its fields."""
    text = str(preset)
    path = sensor_preset_file(text) if text in SENSOR_PRESETS else Path(preset)
    if not path.is_file():
        raise ParameterError(
            f"sensors: {text!r} is neither a preset ({', '.join(SENSOR_PRESETS)}) nor a YAML file"
        )
    return load_yaml(SensorModel, path)


def noise_table(model: SensorModel, periods: int) -> FloatArray:
    """The noise [SI] a :class:`Sensors` of ``model`` adds in periods 0..periods-1, shape (periods, 4).

    The same draws in the same order (one generator, four normals per period): reading k of
    channel i is ``quantise(x_i + table[k, i], step_i)``, which lets a compiled closed loop apply
    this sensor model without a second copy of it.
    """
    std = np.array(
        [
            model.piston_position_noise,
            model.piston_velocity_noise,
            model.load_pressure_noise,
            model.spool_position_noise,
        ]
    )
    return np.asarray(std * np.random.default_rng(model.seed).standard_normal((periods, 4)), dtype=float)


def quantisation_steps(model: SensorModel) -> FloatArray:
    """The quantisation steps of x1..x4 [m, m/s, Pa, m] (0: none), for :func:`quantise`."""
    return np.array(
        [
            model.piston_position_step,
            model.piston_velocity_step,
            model.load_pressure_step,
            model.spool_position_step,
        ]
    )


class Sensors:
    """Applies a :class:`SensorModel` to the true (x1, x2, x3, x4), one draw per control period."""

    def __init__(self, model: SensorModel) -> None:
        self.model = model
        self._std = np.array(
            [
                model.piston_position_noise,
                model.piston_velocity_noise,
                model.load_pressure_noise,
                model.spool_position_noise,
            ]
        )
        self._step = quantisation_steps(model).tolist()
        self._rng = np.random.default_rng(model.seed)
        quantise(0.0, 1.0)  # compiles (or loads) the kernel now, not in the first period of a run
        self._ideal = not np.any(self._std) and not any(self._step)
        self._last_period = -1
        self._last: tuple[float, float, float, float] = (math.nan, math.nan, math.nan, math.nan)

    @property
    def ideal(self) -> bool:
        """True when the readings are the true values (no noise, no quantisation)."""
        return self._ideal

    def measure(self, x1: float, x2: float, x3: float, x4: float) -> tuple[float, float, float, float]:
        """New readings of the true values (one draw; exactly the true values when ideal)."""
        if self._ideal:
            return x1, x2, x3, x4
        values = (np.array([x1, x2, x3, x4]) + self._std * self._rng.standard_normal(4)).tolist()
        out = [float(quantise(value, step)) for value, step in zip(values, self._step, strict=True)]
        return out[0], out[1], out[2], out[3]

    def read(
        self, period: int, x1: float, x2: float, x3: float, x4: float
    ) -> tuple[float, float, float, float]:
        """The readings of control period ``period`` (0, 1, ...): drawn at its first read, then repeated."""
        if period != self._last_period:
            self._last = self.measure(x1, x2, x3, x4)
            self._last_period = period
        return self._last


__all__ = [
    "SENSOR_PRESETS",
    "SensorModel",
    "Sensors",
    "load_sensor_model",
    "noise_table",
    "quantisation_steps",
    "quantise",
    "sensor_preset_file",
]
