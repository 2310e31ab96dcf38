"""The data and results of an identification: the run on the tick grid, one estimate, the whole result,
and the plant file's field and unit of each identified parameter."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RunArrays:
    """A run on an even grid of the controller's ticks: samples at t_k, the command u_k held to t_k+1.

    A missing tick is a NaN row (the fits leave out what touches it). The spool velocity is not
    used: the valve fits need only x4.
    """

    t: FloatArray
    x1: FloatArray
    x2: FloatArray
    x3: FloatArray
    x4: FloatArray
    u: FloatArray
    velocity_derived: bool = False
    """x2 was not recorded and is the derivative of x1 (:func:`velocity_from_position`)."""

    @property
    def period(self) -> float:
        """Median sample spacing [s] (the grid is even; missing ticks are NaN rows)."""
        return float(np.median(np.diff(self.t)))


@dataclass(frozen=True)
class Estimate:
    """One identified parameter: value, 95 % half-width (NaN: no interval), base value, unit."""

    name: str
    value: float
    ci: float
    base: float
    unit: str
    excited: bool = True
    note: str = ""
    on_bound: bool = False
    """The fit ended on a bound of this parameter: the data asked for a value the model does not allow."""
    poor_fit: bool = False
    """The fit this parameter belongs to describes its data poorly (:data:`POOR_FIT_NRMSE_OUTPUT_ERROR`)."""
    derived: float | None = None
    """The value handed to the plant file instead of the estimate, from another fit (Ka, tau from the
    second-order valve when either first-order one is not trusted: both from one model)."""
    derived_from: str = ""

    @property
    def relative_ci(self) -> float:
        """Half-width over |value| (inf for a zero value)."""
        return self.ci / abs(self.value) if self.value != 0.0 else math.inf

    @property
    def trusted(self) -> bool:
        """Excited, inside its bounds and from a fit that describes its data."""
        return self.excited and not self.on_bound and not self.poor_fit

    @property
    def written(self) -> float:
        """The value the plant file (and a design from it) gets: derived, estimate, or base value."""
        if self.derived is not None:
            return self.derived
        return self.value if self.trusted else self.base

    @property
    def source(self) -> str:
        """Where :attr:`written` comes from: 'estimate', 'base' or the fit it was derived from."""
        if self.derived is not None:
            return self.derived_from
        return "estimate" if self.trusted else "base"

    @property
    def flags(self) -> list[str]:
        """Why the estimate is not trusted ('not excited', 'on a bound', 'poor fit'); empty if it is."""
        out = [] if self.excited else ["not excited"]
        if self.on_bound:
            out.append("on a bound")
        if self.poor_fit:
            out.append("poor fit")
        return out


@dataclass
class Identification:
    """What ``identify`` found: the estimates by name, the warnings, and fit statistics."""

    estimates: dict[str, Estimate]
    warnings: list[str] = field(default_factory=list)
    fit: dict[str, float] = field(default_factory=dict)
    curves: dict[str, FloatArray] = field(default_factory=dict)
    duration_s: float = 0.0
    fit_quality: dict[str, str] = field(default_factory=dict)
    """Per fit ('mechanics', 'pressure', 'valve_first_order', 'valve_second_order'): 'good' or 'poor'."""
    design_check: Any = None
    """What :func:`eh_bag.design_check.check_design` predicted for the design from this plant (or None)."""

    def value(self, name: str) -> float:
        """The value to use for ``name``: the estimate when trusted (excited, not on a bound, from a fit
        that describes its data), else what another fit gives for it, else the base value."""
        return self.estimates[name].written


# Plant-file fields of each identified parameter (section, key) in eh_plant_sim/config/plant.yaml.
PLANT_FIELDS: dict[str, tuple[str, str]] = {
    "m": ("plant", "mass"),
    "ks": ("plant", "spring_stiffness"),
    "bd": ("plant", "viscous_damping"),
    "alpha": ("plant", "alpha"),
    "beta": ("plant", "beta"),
    "gamma": ("plant", "gamma"),
    "Ka": ("plant", "valve_gain"),
    "tau": ("plant", "valve_time_constant"),
    "an": ("plant", "valve_an"),
    "bn": ("plant", "valve_bn"),
    "cn": ("plant", "valve_cn"),
    "load_offset": ("disturbance", "load_offset"),
    "load_amplitude": ("disturbance", "load_amplitude"),
    "load_frequency": ("disturbance", "load_frequency"),
    "static_friction": ("disturbance", "static_friction"),
    "coulomb_friction": ("disturbance", "coulomb_friction"),
    "stribeck_velocity": ("disturbance", "stribeck_velocity"),
}
UNITS = {
    "m": "kg",
    "ks": "N/m",
    "bd": "N s/m",
    "alpha": "N/m^3",
    "beta": "1/s",
    "gamma": "sqrt(kg)/(m s^2 sqrt(m))",
    "Ka": "-",
    "tau": "s",
    "an": "1/s^2",
    "bn": "1/s",
    "cn": "1/s^2",
    "load_offset": "N",
    "load_amplitude": "N",
    "load_frequency": "rad/s",
    "load_phase": "rad",
    "static_friction": "N",
    "coulomb_friction": "N",
    "stribeck_velocity": "m/s",
}
