"""Controller presets, overrides and validation (registry, eh_msgs_py.params)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from eh_controller.core.bcsm import BcsmController
from eh_controller.core.config import BcsmConfig, BlockGains, PidConfig
from eh_controller.core.pid import PidController
from eh_controller.core.registry import (
    CONTROLLER_KINDS,
    PRESETS,
    build_controller,
    load_controller_config,
    make_controller,
)
from eh_controller.core.synthesis import SynthesisError
from eh_msgs_py.params import ParameterError


@pytest.mark.parametrize(("kind", "preset"), [(k, p) for k in CONTROLLER_KINDS for p in PRESETS[k]])
def test_every_shipped_preset_builds(kind: str, preset: str) -> None:
    config = load_controller_config(kind, preset)
    assert config.u_max > 0.0
    controller = build_controller(config, sample_time=1e-3)
    assert controller.sample_time == 1e-3


def test_default_presets_and_kinds() -> None:
    assert CONTROLLER_KINDS == ("bcsm-hinf", "bcsm-ref13", "pid")
    assert isinstance(make_controller("bcsm-hinf"), BcsmController)
    assert isinstance(make_controller("pid"), PidController)
    tuned = load_controller_config("bcsm-hinf")
    assert isinstance(tuned, BcsmConfig)
    assert tuned.gain_source == "riccati"
    ref13 = load_controller_config("bcsm-ref13")
    assert isinstance(ref13, BcsmConfig)
    assert not ref13.integral


def test_paper_preset_holds_the_published_values() -> None:
    config = load_controller_config("bcsm-hinf", "paper")
    assert isinstance(config, BcsmConfig)
    assert config.gains == BlockGains(K01=133.33, k1=490.83, k2=38.0, K03=0.423, K3=420.91)
    assert config.law.kind == "sampled-sign"
    assert config.law.u0 == 6.5e7
    assert config.law.observer_gain == 10.0
    assert config.model.beta == 1.0


def test_overrides_change_one_parameter_each() -> None:
    base = load_controller_config("bcsm-hinf")
    changed = load_controller_config("bcsm-hinf", overrides={"block1.gamma1": 0.2, "u_max": 0.015})
    assert isinstance(base, BcsmConfig)
    assert isinstance(changed, BcsmConfig)
    assert changed.block1.gamma1 == 0.2
    assert changed.u_max == 0.015
    assert changed.block3 == base.block3
    nested = load_controller_config("bcsm-hinf", overrides={"block1": {"gamma1": 0.2}, "u_max": 0.015})
    assert nested == changed
    a = make_controller("bcsm-hinf")
    b = make_controller("bcsm-hinf", overrides={"block1.gamma1": 0.2})
    assert isinstance(a, BcsmController)
    assert isinstance(b, BcsmController)
    assert a.gains != b.gains


@pytest.mark.parametrize(
    ("kind", "overrides", "message"),
    [
        ("bcsm-hinf", {"u_max": -1.0}, "u_max"),
        ("bcsm-hinf", {"u_max": math.nan}, "u_max"),
        ("bcsm-hinf", {"block1.gamma1": 0.0}, "gamma1"),
        ("bcsm-hinf", {"block1.q1": -5.0}, "q1"),
        ("bcsm-hinf", {"model.m": 0.0}, "model.m"),
        ("bcsm-hinf", {"law.kind": "bang-bang"}, "law.kind"),
        ("bcsm-hinf", {"law.contraction": 1.0}, "contraction"),
        ("bcsm-hinf", {"block1.no_such": 1.0}, "block1.no_such"),
        ("bcsm-hinf", {"block1": 1.0}, "block1"),
        ("bcsm-hinf", {"block1": {"gamma9": 1.0}}, "block1.gamma9"),
        ("bcsm-ref13", {"gains.K3": 0.0}, "K3"),
        ("bcsm-ref13", {"gain_source": "riccati"}, "integral"),
        ("pid", {"kp": -1.0}, "kp"),
        ("pid", {"ki": math.inf}, "ki"),
    ],
)
def test_invalid_parameters_are_rejected_with_the_reason(
    kind: str, overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(ParameterError, match=message):
        load_controller_config(kind, overrides=overrides)


def test_riccati_without_solution_is_rejected_when_built() -> None:
    # gamma1 below the attainable level 1/m (= 0.0417 for the nominal 24 kg).
    config = load_controller_config("bcsm-hinf", overrides={"block1.gamma1": 0.03})
    with pytest.raises(SynthesisError, match="attainable level"):
        build_controller(config)
    with pytest.raises(ParameterError, match="block 1"):
        make_controller("bcsm-hinf", overrides={"block1.gamma1": 0.03})


def test_unknown_kind_preset_and_sample_time_are_rejected() -> None:
    with pytest.raises(ParameterError, match="unknown kind"):
        load_controller_config("lqr")
    with pytest.raises(ParameterError, match="no preset"):
        load_controller_config("pid", "paper")
    with pytest.raises(ParameterError, match="sample_time"):
        build_controller(PidConfig(), sample_time=0.0)
    with pytest.raises(ParameterError, match="sample_time"):
        make_controller("bcsm-hinf", sample_time=math.nan)
