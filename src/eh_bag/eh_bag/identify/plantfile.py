"""Plant files: the base file read and validated, the identified plant as a mapping and as a commented
plant.yaml."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from eh_bag.identify.errors import PlantFileError
from eh_bag.identify.types import PLANT_FIELDS, Estimate, Identification
from eh_msgs_py.params import ParameterError, from_mapping, to_mapping
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config


def base_values(base: dict[str, Any]) -> dict[str, float]:
    """The base plant file's value of every identified parameter, scale factors applied."""
    disturbance = base["disturbance"]
    out = {name: float(base[section][key]) for name, (section, key) in PLANT_FIELDS.items()}
    out["load_amplitude"] *= float(disturbance["load_scale"])
    out["static_friction"] *= float(disturbance["friction_scale"])
    out["coulomb_friction"] *= float(disturbance["friction_scale"])
    out["load_phase"] = 0.0
    return out


def load_base(path: Path | str | None) -> dict[str, Any]:
    """The base plant file as a mapping (validated as a SimulationConfig); package default when None."""
    try:
        return to_mapping(load_simulation_config(path))
    except ParameterError as err:
        raise PlantFileError(str(err)) from None


def plant_document(result: Identification, base: dict[str, Any]) -> dict[str, Any]:
    """The base plant mapping with the identified values in place (scale factors reset to 1)."""
    document = {key: (dict(value) if isinstance(value, dict) else value) for key, value in base.items()}
    for name, (section, key) in PLANT_FIELDS.items():
        document[section][key] = float(result.value(name))
    document["disturbance"]["load_scale"] = 1.0
    document["disturbance"]["friction_scale"] = 1.0
    return document


def write_plant_yaml(result: Identification, base: dict[str, Any], path: Path, source: str) -> None:
    """Write the identified plant in the schema of eh_plant_sim/config/plant.yaml (validated first)."""
    document = plant_document(result, base)
    try:
        from_mapping(SimulationConfig, document)
    except ParameterError as err:
        raise PlantFileError(f"identified plant is not valid ({err}); nothing written") from None
    lines = [
        f"# Plant identified by `eh-bag identify` from {source} ({result.duration_s:.1f} s).",
        "# Schema of eh_plant_sim/config/plant.yaml. 95 % intervals of the estimates:",
    ]
    for estimate in result.estimates.values():
        flags = ", ".join(estimate.flags).upper()
        flag = (
            ""
            if estimate.trusted and estimate.derived is None
            else f"  ({flags or 'ESTIMATE'}: {_written(estimate)})"
        )
        lines.append(f"#   {estimate.name}: {estimate.value:.6g} +- {estimate.ci:.3g} {estimate.unit}{flag}")
    lines.append("# fits: " + ", ".join(f"{part} {quality}" for part, quality in result.fit_quality.items()))
    lines += [f"# warning: {w}" for w in result.warnings]
    if result.design_check is not None:
        lines += [f"# {line}" for line in result.design_check.lines()]
    text = "\n".join(lines) + "\n" + yaml.safe_dump(document, sort_keys=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def _written(estimate: Estimate) -> str:
    """What the plant file gets for an untrusted estimate, in words."""
    if estimate.derived is not None:
        return f"{estimate.derived:.6g} from the {estimate.derived_from} written"
    return "base value kept"
