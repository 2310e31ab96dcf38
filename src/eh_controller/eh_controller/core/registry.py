"""Build controllers by kind and preset: the one entry point of the node and the offline loop.

Presets are YAML files in ``src/eh_controller/config`` named
``<kind with '-' as '_'>_<preset>.yaml`` (found with
:func:`eh_msgs_py.config.config_file`). Overrides are dotted parameter
paths, e.g. ``{"block1.gamma1": 0.2, "u_max": 0.015}``, or the same as
nested mappings (``{"block1": {"gamma1": 0.2}}``). The node validates a
change with :func:`load_controller_config` and :func:`build_controller`
(both raise :class:`~eh_msgs_py.params.ParameterError` with the reason)
before it swaps the running law.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from eh_controller.core.base import Controller
from eh_controller.core.bcsm import BcsmController
from eh_controller.core.config import BcsmConfig, ControllerConfig, PidConfig
from eh_controller.core.model import design_model_mapping, valve_mapping
from eh_controller.core.pid import PidController
from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, from_mapping

CONTROLLER_KINDS = ("bcsm-hinf", "bcsm-ref13", "pid")
"""The proposed controller (Sec. III), the ref. [13] block-control SM baseline, the PID baseline."""

DEFAULT_PRESETS: dict[str, str] = {"bcsm-hinf": "tuned", "bcsm-ref13": "tuned", "pid": "tuned"}
"""Preset used when none is named."""

PRESETS: dict[str, tuple[str, ...]] = {
    "bcsm-hinf": ("tuned", "paper", "realtime", "driver"),
    "bcsm-ref13": ("tuned",),
    "pid": ("tuned",),
}
"""Presets shipped for each kind."""

_CONFIG_TYPES: dict[str, type[BcsmConfig] | type[PidConfig]] = {
    "bcsm-hinf": BcsmConfig,
    "bcsm-ref13": BcsmConfig,
    "pid": PidConfig,
}


def preset_file_name(kind: str, preset: str) -> str:
    """File name of a preset, e.g. ``bcsm_hinf_tuned.yaml``."""
    return f"{kind.replace('-', '_')}_{preset}.yaml"


def _check_kind(kind: str) -> None:
    if kind not in CONTROLLER_KINDS:
        raise ParameterError(
            f"controller: unknown kind {kind!r}; accepted one of {', '.join(CONTROLLER_KINDS)}"
        )


def _flatten(overrides: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"law": {"kind": "discrete"}}`` -> ``{"law.kind": "discrete"}``: nested and dotted paths alike."""
    flat: dict[str, Any] = {}
    for key, value in overrides.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, path + "."))
        else:
            flat[path] = value
    return flat


def _apply_override(data: dict[str, Any], path: str, value: Any) -> None:
    keys = path.split(".")
    node: Any = data
    for depth, key in enumerate(keys):
        if not isinstance(node, dict) or key not in node:
            where = ".".join(keys[: depth + 1])
            raise ParameterError(f"{where}: unknown parameter (override {path!r})")
        if depth == len(keys) - 1:
            if isinstance(node[key], dict):
                raise ParameterError(f"{path}: is a section, override its parameters one by one")
            node[key] = value
        else:
            node = node[key]


def load_controller_config(
    kind: str,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    design_from: str | Path | None = None,
) -> ControllerConfig:
    """The validated configuration of ``kind`` from its preset with ``overrides`` applied.

    ``design_from``: a plant file (the schema of eh_plant_sim/config/plant.yaml, e.g. written by
    ``eh-bag identify --out``) whose ``plant`` section replaces the preset's design model (8)
    (and the second-order valve of any section that has ``valve_an``/``valve_bn``/``valve_cn``),
    so that the Riccati synthesis (17), (26) runs for that model; ``overrides`` still apply on
    top. The PID has no design model: the file is checked and otherwise unused.
    """
    _check_kind(kind)
    name = DEFAULT_PRESETS[kind] if preset is None else preset
    try:
        path = config_file("eh_controller", preset_file_name(kind, name))
    except FileNotFoundError:
        raise ParameterError(
            f"preset: {kind} has no preset {name!r}; accepted one of {', '.join(PRESETS[kind])}"
        ) from None
    try:
        loaded = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ParameterError(f"{path}: cannot load ({err})") from None
    if not isinstance(loaded, dict):
        raise ParameterError(f"{path}: expected a mapping of parameters")
    data = copy.deepcopy(loaded)
    if design_from is not None and str(design_from):
        model = design_model_mapping(design_from)
        if isinstance(data.get("model"), dict):
            data["model"] = model
        valve = valve_mapping(design_from)
        for section in data.values():
            if isinstance(section, dict) and set(valve) <= set(section):
                section.update(valve)
    for key, value in _flatten(overrides or {}).items():
        _apply_override(data, key, value)
    try:
        return from_mapping(_CONFIG_TYPES[kind], data)
    except ParameterError as err:
        raise ParameterError(f"{kind} preset {name!r}: {err}") from None


def build_controller(config: ControllerConfig, sample_time: float = 1e-3) -> Controller:
    """The controller for a configuration; raises ParameterError (SynthesisError) when (17)/(26) fail."""
    if isinstance(config, PidConfig):
        return PidController(config, sample_time)
    return BcsmController(config, sample_time)


def make_controller(
    kind: str,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    sample_time: float = 1e-3,
    design_from: str | Path | None = None,
) -> Controller:
    """Load, validate and build the controller ``kind`` (one of :data:`CONTROLLER_KINDS`).

    ``design_from``: a plant file whose model the design uses (:func:`load_controller_config`).
    """
    return build_controller(load_controller_config(kind, preset, overrides, design_from), sample_time)
