"""ReferenceConfig: the shipped YAML loads, round-trips, and bad values are rejected by name."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import yaml

from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, load_yaml, save_yaml, to_mapping
from eh_reference.core import KINDS, ReferenceConfig, make_reference


def shipped() -> ReferenceConfig:
    return load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))


def test_shipped_yaml_loads_and_builds_a_reference() -> None:
    config = shipped()
    assert config.kind in KINDS
    sample = make_reference(config, 0.0, 0.0).sample(0.0)
    assert sample.r == 0.0 or config.blend_time == 0.0


def test_yaml_round_trip(tmp_path: Path) -> None:
    config = dataclasses.replace(
        shipped(),
        kind="multisine",
        multisine_frequencies=(0.7, 2.0),
        multisine_amplitudes=(0.01, 0.002),
        multisine_phases=(0.0, 1.0),
        chen_seed=(1.0, 2.0, 3.0),
    )
    path = tmp_path / "reference.yaml"
    save_yaml(config, path)
    assert load_yaml(ReferenceConfig, path) == config


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"kind": "lorenz"}, "kind"),
        ({"chen_step": 0.0}, "chen_step"),
        ({"chen_step": 0.01}, "chen_step"),
        ({"chen_a": -35.0}, "chen_a"),
        ({"chen_scale": 0.0}, "chen_scale"),
        ({"chen_seed": (1.0, 2.0)}, "chen_seed"),
        ({"chen_seed": (1.0, float("nan"), 2.0)}, "chen_seed"),
        ({"chen_warm_up_time": -1.0}, "chen_warm_up_time"),
        ({"blend_time": -0.1}, "blend_time"),
        ({"frequency": 0.0}, "frequency"),
        ({"step_rise_time": 0.0}, "step_rise_time"),
        ({"offset": 2.0}, "offset"),
        ({"multisine_amplitudes": (0.01,)}, "multisine_amplitudes"),
        ({"multisine_phases": (0.0, 0.0)}, "multisine_phases"),
        ({"multisine_frequencies": (-1.0, 1.0, 2.0)}, "multisine_frequencies"),
        (
            {
                "kind": "multisine",
                "multisine_frequencies": (),
                "multisine_amplitudes": (),
                "multisine_phases": (),
            },
            "multisine_frequencies",
        ),
    ],
)
def test_bad_values_are_rejected_by_name(changes: dict[str, Any], name: str) -> None:
    with pytest.raises(ParameterError, match=name):
        ReferenceConfig(**changes)


def write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def test_yaml_with_missing_or_unknown_key_is_rejected(tmp_path: Path) -> None:
    data = to_mapping(ReferenceConfig())
    del data["chen_step"]
    with pytest.raises(ParameterError, match="chen_step: missing"):
        load_yaml(ReferenceConfig, write(tmp_path, data))
    data = to_mapping(ReferenceConfig())
    data["chen_stepp"] = 1e-4
    with pytest.raises(ParameterError, match="chen_stepp: unknown"):
        load_yaml(ReferenceConfig, write(tmp_path, data))


def test_yaml_out_of_range_names_the_range(tmp_path: Path) -> None:
    data = to_mapping(ReferenceConfig())
    data["blend_time"] = -1
    with pytest.raises(ParameterError, match=r"blend_time: -1\.0 is out of range; accepted \[0, 60\] s"):
        load_yaml(ReferenceConfig, write(tmp_path, data))
