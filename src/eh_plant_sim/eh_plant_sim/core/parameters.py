"""Parameters of the electrohydraulic actuator, its disturbance and its simulation.

Values are those of the paper's table (Loukianov et al. 2009, Sec. IV, taken
from its ref. [13]) as recovered in ``shared/paper/NOTES.md``; every value the
extracted text leaves uncertain says so in its field description. All three
dataclasses are frozen and validated at construction (:mod:`eh_msgs_py.params`):
an out-of-range value raises :class:`~eh_msgs_py.params.ParameterError` naming
the parameter and the accepted range, and :func:`load_yaml` rejects missing and
unknown keys. The full default configuration is ``config/plant.yaml``.

Pure Python: importing this module does not import numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, load_yaml, spec, validate_fields

STATE_NAMES = ("x1", "x2", "x3", "x4", "x5")
"""Simulation-plant states: piston position [m], piston velocity [m/s], load
pressure [Pa], spool position [m], spool velocity [m/s]."""

_TIME_GRID_TOLERANCE = 1e-9
"""Relative tolerance when checking that one time step is an integer multiple of another."""


@dataclass(frozen=True)
class PlantParameters:
    """Physical constants of the actuator: eqs. (2), (5), (6), (8) and the Sec. IV plant."""

    mass: float = spec(
        24.0, unit="kg", low=0.0, low_inclusive=False, description="m, moving mass (piston and load)"
    )
    spring_stiffness: float = spec(
        16010.0,
        unit="N/m",
        low=0.0,
        description=(
            "ks, load spring stiffness; medium confidence: the paper prints '16 010', "
            "one public model file of this plant has 1610"
        ),
    )
    viscous_damping: float = spec(310.0, unit="N/(m/s)", low=0.0, description="bd, load viscous damping")
    supply_pressure: float = spec(
        1.03e7, unit="Pa", low=0.0, low_inclusive=False, description="Ps, supply pressure"
    )
    piston_area: float = spec(
        3.26e-4, unit="m^2", low=0.0, low_inclusive=False, description="La (Lambda_a), piston area"
    )
    alpha: float = spec(
        1.51e10,
        unit="N/m^3",
        low=0.0,
        low_inclusive=False,
        description="alpha = 4 La beta_e / Vt, pressure rise per piston velocity, eq. (5)",
    )
    beta: float = spec(
        1.0,
        unit="1/s",
        low=0.0,
        description=(
            "beta = 4 Ctm beta_e / Vt, leakage decay rate, eq. (5); medium-high confidence: "
            "the digit is lost in the text, 1 1/s is the value of the public model files"
        ),
    )
    gamma: float = spec(
        7.28e8,
        unit="sqrt(kg)/(m s^2 sqrt(m))",
        low=0.0,
        low_inclusive=False,
        description="gamma = 4 Cd w beta_e / (Vt sqrt(rho)), orifice flow gain, eq. (5)",
    )
    valve_gain: float = spec(
        0.947, unit="-", low=0.0, low_inclusive=False, description="Ka, servovalve DC gain (= cn/an), eq. (7)"
    )
    valve_time_constant: float = spec(
        0.0017,
        unit="s",
        low=0.0,
        low_inclusive=False,
        description="tau, first-order servovalve time constant of the design model, eq. (7)",
    )
    valve_an: float = spec(
        2.5676e5,
        unit="1/s^2",
        low=0.0,
        low_inclusive=False,
        description="an, second-order servovalve stiffness term (sqrt(an) = 507 rad/s), eq. (6)",
    )
    valve_bn: float = spec(
        6.2529e2,
        unit="1/s",
        low=0.0,
        description="bn, second-order servovalve damping term (damping ratio 0.62), eq. (6)",
    )
    valve_cn: float = spec(
        2.4315e5, unit="1/s^2", description="cn, second-order servovalve input gain, eq. (6)"
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class DisturbanceParameters:
    """External load and friction: w(x2, t) = M(t) + Fr(x2), Sec. IV and eq. (46).

    M(t) = load_offset + load_scale load_amplitude sin(load_frequency t) when
    ``load_enabled``; Fr is Karnopp stick-slip plus a Stribeck branch (see
    :func:`eh_plant_sim.core.plant.friction_force`) scaled by ``friction_scale``
    when ``friction_enabled``. Each term switched off contributes exactly 0 N.
    """

    load_enabled: bool = spec(True, description="apply the external load M(t) = 1500 + 240 sin(12 t) N")
    load_offset: float = spec(1500.0, unit="N", description="constant part of the external load M(t)")
    load_amplitude: float = spec(240.0, unit="N", low=0.0, description="amplitude of the sinusoidal load")
    load_frequency: float = spec(12.0, unit="rad/s", low=0.0, description="angular frequency of the load")
    load_scale: float = spec(
        1.0,
        unit="-",
        low=0.0,
        description="factor on the sinusoidal load amplitude (robustness sweeps); the offset is not scaled",
    )
    friction_enabled: bool = spec(True, description="apply the friction Fr(x2) of eq. (46)")
    static_friction: float = spec(
        225.0, unit="N", low=0.0, description="stick (static) friction level inside the stick band"
    )
    coulomb_friction: float = spec(
        100.0, unit="N", low=0.0, description="Coulomb level the Stribeck branch decays to"
    )
    stribeck_velocity: float = spec(
        0.013,
        unit="m/s",
        low=0.0,
        low_inclusive=False,
        description="Stribeck velocity of the exponential decay; low-medium confidence (garbled exponent)",
    )
    stick_velocity: float = spec(
        0.01, unit="m/s", low=0.0, description="half-width of the stick band |x2| <= stick_velocity"
    )
    friction_sample_time: float = spec(
        1e-4,
        unit="s",
        low=0.0,
        low_inclusive=False,
        description="delta of eq. (46): the stick branch uses the sign of the x2 increment over this step",
    )
    friction_scale: float = spec(1.0, unit="-", low=0.0, description="factor on the whole friction force")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class EndStops:
    """The cylinder's end caps: a stiff, damped contact at ``lower`` / ``upper`` (the URDF's joint limit).

    Defaults: the shipped URDF (eh_bringup/urdf/eh_rig.urdf, -/+75 mm). Stiffness 1e8 N/m (a steel end
    cap through the rod and its mounts: 0.03 mm under the largest pressure force La Ps), damping 2.4e4
    N s/m (a damping ratio of 0.25 with the 24 kg mass, so an impact rebounds as a hard stop does).
    """

    enabled: bool = spec(True, description="the piston meets end stops at lower / upper")
    lower: float = spec(-0.075, unit="m", low=-1.0, high=1.0, description="lower end stop (URDF limit lower)")
    upper: float = spec(0.075, unit="m", low=-1.0, high=1.0, description="upper end stop (URDF limit upper)")
    stiffness: float = spec(1e8, unit="N/m", low=0.0, low_inclusive=False, description="contact stiffness")
    damping: float = spec(2.4e4, unit="N/(m/s)", low=0.0, description="contact damping")

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.lower < self.upper:
            raise ParameterError(f"lower: {self.lower:g} m must be below upper {self.upper:g} m")


@dataclass(frozen=True)
class SimulationConfig:
    """Plant, disturbance and the time grid of one simulation.

    The plant is advanced one ``control_period`` at a time with the input held
    (zero-order hold), in ``substeps`` fixed RK4 steps. The friction sample
    time must be an integer multiple of the sub-step and the control period an
    integer multiple of the friction sample time, so that the discrete-time
    increment of eq. (46) is sampled exactly on the integration grid.
    """

    plant: PlantParameters = spec(PlantParameters(), description="physical constants")
    disturbance: DisturbanceParameters = spec(DisturbanceParameters(), description="load and friction")
    control_period: float = spec(
        1e-3, unit="s", low=0.0, low_inclusive=False, description="zero-order-hold period of the input"
    )
    substeps: int = spec(10, unit="-", low=1, description="RK4 sub-steps per control period")
    initial_state: tuple[float, ...] = spec(
        (0.0, 0.0, 0.0, 0.0, 0.0),
        unit="SI",
        description="x1 [m], x2 [m/s], x3 [Pa], x4 [m], x5 [m/s] at time 0",
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if len(self.initial_state) != len(STATE_NAMES):
            raise ParameterError(
                f"initial_state: expected {len(STATE_NAMES)} values (x1..x5), got {len(self.initial_state)}"
            )
        supply = self.plant.supply_pressure
        if abs(self.initial_state[2]) > supply:
            raise ParameterError(
                f"initial_state[2]: load pressure {self.initial_state[2]!r} Pa is out of range; "
                f"accepted [-{supply:g}, {supply:g}] Pa (|x3| <= supply_pressure)"
            )
        step = self.control_period / self.substeps
        if not _is_multiple(self.disturbance.friction_sample_time, step):
            raise ParameterError(
                f"substeps: sub-step {step:g} s must divide disturbance.friction_sample_time "
                f"{self.disturbance.friction_sample_time:g} s into an integer number of steps"
            )
        if not _is_multiple(self.control_period, self.disturbance.friction_sample_time):
            raise ParameterError(
                f"control_period: {self.control_period:g} s must be an integer multiple of "
                f"disturbance.friction_sample_time {self.disturbance.friction_sample_time:g} s"
            )

    @property
    def substep(self) -> float:
        """Internal integration step h = control_period / substeps [s]."""
        return self.control_period / self.substeps

    @property
    def substeps_per_friction_sample(self) -> int:
        """Sub-steps in one friction sample time delta (an exact integer, see the checks)."""
        return round(self.disturbance.friction_sample_time / self.substep)


def _is_multiple(long: float, short: float) -> bool:
    ratio = long / short
    return round(ratio) >= 1 and math.isclose(ratio, round(ratio), rel_tol=_TIME_GRID_TOLERANCE)


def default_config_path() -> Path:
    """Path of the package's default configuration, ``config/plant.yaml``."""
    return config_file("eh_plant_sim", "plant.yaml")


def load_simulation_config(path: str | Path | None = None) -> SimulationConfig:
    """Load a :class:`SimulationConfig` from YAML (the package default when ``path`` is None).

    Raises ParameterError (with the file name) for every user error.
    """
    return load_yaml(SimulationConfig, default_config_path() if path is None else path)
