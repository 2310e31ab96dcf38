"""The controller's own copy of the nominal design model, eq. (8).

This is the controller's *belief* about the actuator: it may differ from the
plant being driven (the robustness sweep perturbs the plant, never this).
Defaults are the paper's table (Sec. IV) as recovered in NOTES.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from eh_msgs_py.params import ParameterError, spec, validate_fields

PLANT_FILE_KEYS: dict[str, str] = {
    "m": "mass",
    "ks": "spring_stiffness",
    "bd": "viscous_damping",
    "La": "piston_area",
    "alpha": "alpha",
    "beta": "beta",
    "gamma": "gamma",
    "Ps": "supply_pressure",
    "Ka": "valve_gain",
    "tau": "valve_time_constant",
}
"""Design-model field -> key of the ``plant:`` section of a plant file (eh_plant_sim/config/plant.yaml,
or what ``eh-bag identify --out`` writes). The schema is read here, not imported: the controller
package does not depend on the simulator's."""

VALVE_FILE_KEYS: dict[str, str] = {"valve_an": "valve_an", "valve_bn": "valve_bn", "valve_cn": "valve_cn"}
"""Second-order servovalve (6) keys of the plant file, for configuration sections that use them."""


@dataclass(frozen=True)
class DesignModel:
    """Nominal parameters of the design model, eq. (8) (first-order servovalve)."""

    m: float = spec(24.0, unit="kg", low=0.0, low_inclusive=False, description="moving mass")
    ks: float = spec(
        16010.0, unit="N/m", low=0.0, description="load spring stiffness (paper prints '16 010')"
    )
    bd: float = spec(310.0, unit="N/(m/s)", low=0.0, description="load viscous damping")
    La: float = spec(3.26e-4, unit="m^2", low=0.0, low_inclusive=False, description="piston area")
    alpha: float = spec(
        1.51e10, unit="N/m^3", low=0.0, low_inclusive=False, description="4 La beta_e / Vt, eq. (5)"
    )
    beta: float = spec(
        1.0,
        unit="1/s",
        low=0.0,
        description="leakage rate 4 Ctm beta_e / Vt, eq. (5); digit lost in the text",
    )
    gamma: float = spec(
        7.28e8,
        unit="sqrt(kg)/(m s^2 sqrt(m))",
        low=0.0,
        low_inclusive=False,
        description="orifice flow gain, eq. (5)",
    )
    Ps: float = spec(1.03e7, unit="Pa", low=0.0, low_inclusive=False, description="supply pressure")
    Ka: float = spec(0.947, unit="-", low=0.0, low_inclusive=False, description="servovalve DC gain, eq. (7)")
    tau: float = spec(
        0.0017, unit="s", low=0.0, low_inclusive=False, description="servovalve time constant, eq. (7)"
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def a21(self) -> float:
        """ks / m [1/s^2], eq. (12)."""
        return self.ks / self.m

    @property
    def a22(self) -> float:
        """bd / m [1/s], eq. (12)."""
        return self.bd / self.m

    @property
    def b2(self) -> float:
        """La / m [m^2/kg], eq. (12)."""
        return self.La / self.m

    @property
    def g2(self) -> float:
        """1 / m [1/kg], gain of the unknown force w in eq. (12)."""
        return 1.0 / self.m


def plant_file_section(path: str | Path) -> dict[str, Any]:
    """The ``plant:`` mapping of a plant file; ParameterError (with the file) when it is not one."""
    source = Path(path)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8"))
    except OSError as err:
        raise ParameterError(f"design_from: {source}: cannot read ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise ParameterError(f"design_from: {source}: invalid YAML ({err})") from None
    plant = data.get("plant") if isinstance(data, dict) else None
    if not isinstance(plant, dict):
        raise ParameterError(f"design_from: {source}: no 'plant' section (expected a plant.yaml)")
    missing = [key for key in (*PLANT_FILE_KEYS.values(), *VALVE_FILE_KEYS.values()) if key not in plant]
    if missing:
        raise ParameterError(f"design_from: {source}: plant.{missing[0]}: missing parameter")
    return plant


def design_model_mapping(path: str | Path) -> dict[str, Any]:
    """The design model (8) of a plant file, as the ``model`` section of a controller configuration."""
    plant = plant_file_section(path)
    return {field: plant[key] for field, key in PLANT_FILE_KEYS.items()}


def valve_mapping(path: str | Path) -> dict[str, Any]:
    """The second-order servovalve (6) of a plant file: valve_an, valve_bn, valve_cn."""
    plant = plant_file_section(path)
    return {field: plant[key] for field, key in VALVE_FILE_KEYS.items()}
