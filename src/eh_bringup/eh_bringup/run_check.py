"""Every value of an ``eh-bringup`` run checked before anything starts, as the nodes check it.

A bad value must not start the container, fail inside it and leave an
empty bag behind: ``eh-bringup`` refuses it first, with one line naming the
option, the value and what is accepted (exit 2), and creates nothing. The
checks are the nodes' own, not a copy:

- each node's declarations (``parameter_specs``/``declared_specs`` of its
  module: default, type, range, choices; what rclpy and the node refuse at
  start), through :func:`eh_msgs_py.validation.check_declared`;
- each node's value checks: the controller's (time mode, timing, the law's
  kind, preset, overrides and design file as its configure loads them), the
  reference's profile (file, kind, blend), the simulator's plant file and
  sensor model;
- the namespace by rclpy's rule (``__ns`` must be absolute), the duration,
  the layout and mode.

The values are checked as the run would pass them (``build_params``), layer
by layer: the params file (the mode's preset or ``--params-file``), then
``--controller``, ``--preset``, ``--overrides``, ``--reference``, then each
``--param``; the first layer that brings a refused value is the option the
message names. The node modules are imported for it (about 0.8 s of CPU);
the cheap checks come first.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from eh_bringup.node_parameters import WILDCARD
from eh_msgs_py.params import ParameterError, flatten, from_mapping, to_mapping

NodeCheck = Callable[[dict[str, Any], dict[str, Any]], None]
"""A node's check of its values: all of them (every declared name, defaults filled in), and the given ones
(the dataclass sections, ``limits.*``, ``sensors.*``, take their defaults elsewhere: the sensor preset)."""


def check_namespace(namespace: str) -> None:
    """ParameterError unless ``namespace`` is empty (none pushed) or a namespace rcl takes for ``__ns``."""
    if not namespace:
        return
    from rclpy.exceptions import InvalidNamespaceException  # noqa: PLC0415 - rclpy's own rule
    from rclpy.validate_namespace import validate_namespace  # noqa: PLC0415

    try:
        validate_namespace(namespace)
    except InvalidNamespaceException as err:
        reason = str(err).splitlines()[0].removeprefix("Invalid namespace: ").rstrip(":")
        raise ParameterError(
            f"--namespace {namespace}: {reason}; accepted an absolute namespace of letters, digits, _ and / "
            "(e.g. /eh; no token starting with a digit), or '' for none"
        ) from None


def check_duration(duration: float) -> None:
    """ParameterError unless ``duration`` is a positive, finite number of seconds."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ParameterError(
            f"--duration {duration:g}: not accepted; accepted a number of seconds in (0, inf)"
        )


def _controller() -> tuple[dict[str, Any], NodeCheck]:
    from eh_controller.node import ControllerNode, declared_specs  # noqa: PLC0415 - only when checking
    from eh_msgs_py.conversions import SensorLimits  # noqa: PLC0415
    from eh_msgs_py.validation import resolve_time_mode  # noqa: PLC0415

    def check(values: dict[str, Any], given: dict[str, Any]) -> None:
        plain = {name: values[name] for name in ControllerNode.parameter_specs()}
        ControllerNode._check_values(plain)  # the node's own check, at construction and configure
        resolve_time_mode(plain["mode"], bool(values.get("use_sim_time", False)))
        _section(SensorLimits(), "limits.", given)

    return declared_specs(), check


def _reference() -> tuple[dict[str, Any], NodeCheck]:
    from eh_msgs_py.validation import check_node_values, resolve_time_mode  # noqa: PLC0415
    from eh_reference.node import ReferenceNode  # noqa: PLC0415

    def check(values: dict[str, Any], given: dict[str, Any]) -> None:
        check_node_values(values)
        resolve_time_mode(values["mode"], bool(values.get("use_sim_time", False)))
        ReferenceNode.reference_config(values)

    return ReferenceNode.parameter_specs(), check


def _simulator() -> tuple[dict[str, Any], NodeCheck]:
    from eh_msgs_py.validation import check_node_values, resolve_time_mode  # noqa: PLC0415
    from eh_plant_sim.parameters import declared_specs, sensor_model, simulation_config  # noqa: PLC0415

    def check(values: dict[str, Any], given: dict[str, Any]) -> None:
        check_node_values(values)
        resolve_time_mode(values["mode"], bool(values.get("use_sim_time", False)), owns_time=True)
        simulation_config(values)
        # The preset gives the sensors.* defaults; each one given wins (as the node declares them).
        _section(sensor_model(values["sensors_preset"]), "sensors.", given)

    return declared_specs(), check


def _recorder() -> tuple[dict[str, Any], NodeCheck]:
    from eh_bag.recorder_node import parameter_specs  # noqa: PLC0415

    return parameter_specs(), lambda values, given: None


NODE_CHECKS: dict[str, Callable[[], tuple[dict[str, Any], NodeCheck]]] = {
    "controller_node": _controller,
    "reference_node": _reference,
    "plant_sim_node": _simulator,
    "recorder_node": _recorder,
}
"""Node name -> what it declares (name -> (default, descriptor)) and its own check of the values."""


def _section(default: Any, prefix: str, values: Mapping[str, Any]) -> None:
    """The dataclass a node builds from its ``prefix``-ed parameters (cross-field rules included)."""
    given = {name[len(prefix) :]: value for name, value in values.items() if name.startswith(prefix)}
    data = {**to_mapping(default), **given}
    from_mapping(type(default), data, prefix=prefix)


def _prefixed(node: str, err: ParameterError, names: Mapping[str, Any]) -> str:
    """``err`` of ``node``'s check as ``node.parameter: ...`` when it names one, else ``node: ...``."""
    text = " ".join(str(err).split())
    return f"{node}.{text}" if text.split(":", 1)[0] in names else f"{node}: {text}"


class _Checker:
    """The nodes' declarations and checks, loaded once per node."""

    def __init__(self) -> None:
        self._loaded: dict[str, tuple[dict[str, Any], NodeCheck]] = {}

    def check_node(self, node: str, given: Mapping[str, Any]) -> None:
        """ParameterError (one line, ``node.parameter: ...``) unless ``node`` accepts ``given``."""
        if node not in NODE_CHECKS:
            return
        if node not in self._loaded:
            self._loaded[node] = NODE_CHECKS[node]()
        specs, check = self._loaded[node]
        from eh_msgs_py.validation import check_declared  # noqa: PLC0415

        values = flatten(given)
        check_declared(specs, values, prefix=f"{node}.")
        full = {name: default for name, (default, _) in specs.items()}
        full.update(values)
        try:
            check(full, values)
        except ParameterError as err:
            raise ParameterError(_prefixed(node, err, specs)) from None


def _value_text(value: Any) -> str:
    return "''" if value == "" else str(value)


def check_run_values(
    options: Any, build: Callable[[Any], dict[str, dict[str, Any]]], source: str, nodes: set[str]
) -> None:
    """ParameterError (one line: option, value, what is accepted) for the first value of a run that a
    node would refuse.

    ``options``: the run's RunOptions; ``build``: its params as the run passes them, from options;
    ``source``: how the params file is named in a message; ``nodes``: the nodes the run starts.
    """
    base = dataclasses.replace(
        options, controller=None, preset=None, overrides="", reference=None, node_params={}
    )
    layers: list[tuple[str, Any]] = [(source, base)]
    current = base
    for label, change in (
        (f"--controller {options.controller}", {"controller": options.controller}),
        (f"--preset {_value_text(options.preset)}", {"preset": options.preset}),
        (f"--overrides {options.overrides!r}", {"overrides": options.overrides}),
        (f"--reference {options.reference}", {"reference": options.reference}),
    ):
        value = next(iter(change.values()))
        if value is None or (value == "" and label.startswith("--overrides")):
            continue
        current = dataclasses.replace(current, **change)
        layers.append((label, current))
    given: dict[str, dict[str, Any]] = {}
    for node, values in options.node_params.items():
        for name, value in values.items():
            given.setdefault(node, {})[name] = value
            current = dataclasses.replace(current, node_params={n: dict(v) for n, v in given.items()})
            layers.append((f"--param {node}.{name}={_value_text(value)}", current))
    checker = _Checker()
    previous: dict[str, dict[str, Any]] = {}
    for label, layer in layers:
        params = build(layer)
        for node in sorted(nodes):
            # A /** section applies to every node (its own section wins where both set a name).
            section = {**params.get(WILDCARD, {}), **params.get(node, {})}
            if section == previous.get(node):
                continue  # unchanged by this layer: checked already
            try:
                checker.check_node(node, section)
            except ParameterError as err:
                raise ParameterError(f"{label}: {err}") from None
        previous = params


PLACEHOLDER_DIR = Path("<run>")
"""The run folder the check builds the params with (nothing is created)."""
