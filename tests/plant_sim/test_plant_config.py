"""Plant configuration: the shipped plant.yaml, YAML round trip, rejection messages."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import yaml

from eh_msgs_py.params import ParameterError, save_yaml, to_mapping
from eh_plant_sim.core import (
    DisturbanceParameters,
    PlantParameters,
    SimulationConfig,
    default_config_path,
    load_simulation_config,
)


def test_shipped_yaml_is_the_paper_configuration() -> None:
    config = load_simulation_config()
    assert config == SimulationConfig()
    assert config.plant.beta == 1.0
    assert config.plant.spring_stiffness == 16010.0
    assert config.substep == pytest.approx(1e-4)
    assert config.substeps_per_friction_sample == 1


def test_round_trip(tmp_path: Path) -> None:
    config = SimulationConfig(
        plant=dataclasses.replace(PlantParameters(), mass=30.0, spring_stiffness=1610.0),
        disturbance=DisturbanceParameters(load_enabled=False, friction_scale=2.0, load_scale=0.5),
        substeps=20,
        initial_state=(0.01, 0.0, 1e6, 0.0, 0.0),
    )
    path = tmp_path / "plant.yaml"
    save_yaml(config, path)
    assert load_simulation_config(path) == config


def edited(tmp_path: Path, section: str | None, key: str, value: Any) -> Path:
    data = yaml.safe_load(default_config_path().read_text(encoding="utf-8"))
    target = data if section is None else data[section]
    if value is None:
        del target[key]
    else:
        target[key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        ("plant", "mass", -1.0, r"plant\.mass: -1\.0 is out of range; accepted \(0, inf\) kg"),
        (
            "plant",
            "supply_pressure",
            0.0,
            r"plant\.supply_pressure: 0\.0 is out of range; accepted \(0, inf\) Pa",
        ),
        ("plant", "mass", None, r"plant\.mass: missing parameter"),
        ("plant", "masss", 24.0, r"plant\.masss: unknown parameter"),
        ("disturbance", "friction_scale", -0.5, r"disturbance\.friction_scale: -0\.5 is out of range"),
        ("disturbance", "load_enabled", "maybe", r"disturbance\.load_enabled: expected true or false"),
        (None, "substeps", 3, r"substeps: sub-step .* must divide disturbance\.friction_sample_time"),
        (None, "initial_state", [0.0, 0.0], r"initial_state: expected 5 values"),
        (None, "initial_state", [0.0, 0.0, 2.0e7, 0.0, 0.0], r"initial_state\[2\]: load pressure"),
    ],
)
def test_bad_values_are_rejected_by_name(
    tmp_path: Path, section: str | None, key: str, value: Any, message: str
) -> None:
    path = edited(tmp_path, section, key, value)
    with pytest.raises(ParameterError, match=message) as caught:
        load_simulation_config(path)
    assert str(path) in str(caught.value)


def test_control_period_must_hold_whole_friction_samples() -> None:
    with pytest.raises(ParameterError, match=r"control_period: .* integer multiple"):
        SimulationConfig(control_period=1.5e-4, substeps=3)


def test_every_field_documents_a_unit_or_is_a_switch() -> None:
    mapping = to_mapping(SimulationConfig())
    assert set(mapping) == {"plant", "disturbance", "control_period", "substeps", "initial_state"}
    for cls in (PlantParameters, DisturbanceParameters):
        for field in dataclasses.fields(cls):
            assert field.metadata["spec"].description, field.name
