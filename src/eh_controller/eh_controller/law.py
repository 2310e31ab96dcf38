"""The law the node runs: built from the core's registry by kind, preset and overrides (no rclpy).

:func:`build_law` runs the design (the H-infinity Riccati equations (17) and (26) of the paper for
the block-control laws, the discrete-time sliding mode on z4 of (29)-(32)) for the node's sample time
and warms the law's numba kernels up; :func:`check_law_config` only loads the configuration, what a
parameter check before start can afford.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import yaml

from eh_controller.core.base import Controller
from eh_controller.core.registry import build_controller, load_controller_config
from eh_msgs_py.params import ParameterError, yaml_error_text
from eh_msgs_py.samples import Measurement, ReferenceSample


def parse_overrides(text: str) -> dict[str, Any]:
    """The ``controller_overrides`` parameter: a YAML mapping (empty string: none)."""
    if not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ParameterError(
            f"controller_overrides: invalid YAML ({yaml_error_text(err)}); accepted a YAML mapping of "
            "config paths, e.g. '{u_max: 0.008}'"
        ) from None
    if not isinstance(data, Mapping):
        raise ParameterError("controller_overrides: expected a YAML mapping, e.g. '{u_max: 0.008}'")
    return dict(data)


def build_law(
    kind: str, preset: str, overrides_text: str, sample_time: float, design_from: str = ""
) -> tuple[Controller, float]:
    """(controller, u_max) from the core's registry; ParameterError with the reason if refused.

    ``design_from``: a plant file whose model the design uses (empty: the preset's model).
    """
    overrides = parse_overrides(overrides_text)
    try:
        config = load_controller_config(kind, preset or None, overrides, design_from or None)
        controller = build_controller(config, sample_time)
    except (ValueError, KeyError, FileNotFoundError) as err:
        raise ParameterError(str(err).strip("'\"")) from None
    # A throwaway step and hold load (or compile) the law's numba kernels now, not in the first tick
    # or at the first fault of the run: measured 690 ms for the first step, 7.7 ms for the first hold.
    controller.step(Measurement(0.0, 0.0, 0.0, 0.0, 0.0), ReferenceSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    controller.hold()
    controller.reset()
    return controller, float(config.u_max)


def check_law_config(kind: str, preset: str, overrides_text: str, design_from: str = "") -> None:
    """ParameterError (one line, naming the parameter) unless the law's configuration loads: what
    :func:`build_law` reads before its synthesis and warm-up."""
    try:
        load_controller_config(kind, preset or None, parse_overrides(overrides_text), design_from or None)
    except (ValueError, KeyError, FileNotFoundError) as err:  # ParameterError is a ValueError
        text = str(err).strip("'\"") if isinstance(err, KeyError) else str(err)
        raise ParameterError(" ".join(text.split())) from None
