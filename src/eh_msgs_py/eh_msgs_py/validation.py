"""Run-time validation shared by the nodes: rejection counting and ROS parameter declaration.

- :class:`RejectionCounter` counts the rejections of :mod:`eh_msgs_py.conversions`
  per topic and reason, for /diagnostics and throttled logging.
- :func:`descriptor` and :func:`declare_dataclass` turn the :func:`eh_msgs_py.params.spec`
  of a parameter dataclass into ROS parameter descriptors (description with
  the unit, numeric range), so a node's parameters carry the same ranges as
  the core's dataclass and rclpy rejects an out-of-range set with a reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from collections import Counter
from collections.abc import Mapping
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor  # type: ignore[import-untyped]

from eh_msgs_py import topics
from eh_msgs_py.conversions import Rejection
from eh_msgs_py.diagnostics import KEY_REJECTED_PREFIX, KEY_REJECTED_TOTAL
from eh_msgs_py.params import ParameterError, Spec, field_spec, from_mapping
from eh_msgs_py.runtime.scheduling import parse_cpus
from eh_msgs_py.runtime.spinning import EXECUTORS

T = TypeVar("T")

_FLOAT_BIG = 1.0e300
_INT_BIG = 2**62
_CHOICES = "one of: "
"""Prefix of a descriptor's ``additional_constraints`` that lists its accepted strings (JSON)."""


class RejectionCounter:
    """Counts rejected messages per ``topic.reason``; totals survive :meth:`window`."""

    def __init__(self) -> None:
        self.totals: Counter[str] = Counter()
        self._window: Counter[str] = Counter()
        self.last: Rejection | None = None
        self.last_topic = ""

    def add(self, topic: str, rejection: Rejection) -> None:
        """Count one rejected message on ``topic``."""
        key = f"{topic}.{rejection.reason}"
        self.totals[key] += 1
        self._window[key] += 1
        self.last = rejection
        self.last_topic = topic

    @property
    def total(self) -> int:
        """Rejected messages since start."""
        return sum(self.totals.values())

    def window(self) -> tuple[int, dict[str, int]]:
        """(rejections since the previous call, diagnostics values of the running totals)."""
        recent = sum(self._window.values())
        self._window.clear()
        values = {KEY_REJECTED_PREFIX + key: count for key, count in sorted(self.totals.items())}
        values[KEY_REJECTED_TOTAL] = self.total
        return recent, values


def descriptor(
    description: str,
    *,
    low: float | None = None,
    high: float | None = None,
    integer: bool = False,
    read_only: bool = False,
    choices: tuple[str, ...] | None = None,
) -> ParameterDescriptor:
    """A ROS parameter descriptor with a description and an inclusive numeric range."""
    listed = ", ".join(repr(c) if c == "" else c for c in choices or ())
    text = description if choices is None else f"{description} (one of: {listed})"
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if choices is not None:
        # ROS's field for constraints its ranges cannot say; check_value reads the choices back.
        desc.additional_constraints = _CHOICES + json.dumps(list(choices))
    if low is not None or high is not None:
        if integer:
            desc.integer_range = [
                IntegerRange(
                    from_value=int(-_INT_BIG if low is None else low),
                    to_value=int(_INT_BIG if high is None else high),
                    step=1,
                )
            ]
        else:
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(-_FLOAT_BIG if low is None else low),
                    to_value=float(_FLOAT_BIG if high is None else high),
                    step=0.0,
                )
            ]
    return desc


def spec_descriptor(sp: Spec, hint: Any, read_only: bool = False) -> ParameterDescriptor:
    """Descriptor of one dataclass field: its description, unit and range.

    Open interval ends are declared as closed ones (ROS ranges are inclusive);
    the dataclass check at construction still rejects the boundary itself.
    """
    unit = "" if sp.unit == "-" else f" [{sp.unit}]"
    numeric = hint in (int, float)
    return descriptor(
        f"{sp.description}{unit}; accepted {sp.range_text()}",
        low=sp.low if numeric else None,
        high=sp.high if numeric else None,
        integer=hint is int,
        read_only=read_only,
        choices=sp.choices,
    )


def descriptor_choices(desc: ParameterDescriptor) -> tuple[str, ...] | None:
    """The accepted strings of a :func:`descriptor` made with ``choices`` (None: any)."""
    text = str(desc.additional_constraints)
    return tuple(json.loads(text[len(_CHOICES) :])) if text.startswith(_CHOICES) else None


_TYPE_NAMES = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def _bound(value: float, big: float) -> str:
    return "inf" if value >= big else "-inf" if value <= -big else f"{value:g}"


def accepted_text(default: Any, desc: ParameterDescriptor) -> str:
    """What a parameter declared with ``default`` and ``desc`` accepts, in words (one line)."""
    choices = descriptor_choices(desc)
    if choices is not None:
        return "one of " + ", ".join(repr(c) if c == "" else c for c in choices)
    kind = _TYPE_NAMES.get(type(default), f"a list like {default!r}")
    if desc.floating_point_range:
        r = desc.floating_point_range[0]
        return f"{kind} in [{_bound(r.from_value, _FLOAT_BIG)}, {_bound(r.to_value, _FLOAT_BIG)}]"
    if desc.integer_range:
        r = desc.integer_range[0]
        return f"{kind} in [{_bound(r.from_value, _INT_BIG)}, {_bound(r.to_value, _INT_BIG)}]"
    return kind


def _same_type(default: Any, value: Any) -> bool:
    """rclpy's rule: an override has the declared parameter's type (the default's; no int for a double)."""
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            return False
        item = type(default[0]) if default else None
        return item is None or all(type(v) is item for v in value)
    return type(value) is type(default)


def check_value(name: str, value: Any, default: Any, desc: ParameterDescriptor) -> None:
    """ParameterError (one line: name, value, what is accepted) unless ``value`` passes what a node
    declared with ``default`` and ``desc`` checks at start: the type and the range (rclpy refuses
    those at declaration) and the choices (:func:`check_declared`). The pre-start check of eh-bringup
    and the nodes use it alike."""
    accepted = accepted_text(default, desc)
    if not _same_type(default, value):
        hint = " with a decimal point (ROS takes no integer for it)" if isinstance(default, float) else ""
        wanted = _TYPE_NAMES.get(type(default), "a list")
        raise ParameterError(f"{name}: {value!r} is not {wanted}{hint}; accepted {accepted}")
    choices = descriptor_choices(desc)
    if choices is not None and value not in choices:
        raise ParameterError(f"{name}: {value!r} is not accepted; accepted {accepted}")
    if isinstance(value, float) and desc.floating_point_range:
        r = desc.floating_point_range[0]
        low, high = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
        edge = any(math.isclose(value, b, rel_tol=1e-6) for b in (low, high))
        if not edge and not low < value < high:
            raise ParameterError(f"{name}: {value!r} is out of range; accepted {accepted}")
    if isinstance(value, int) and not isinstance(value, bool) and desc.integer_range:
        r = desc.integer_range[0]
        if not min(r.from_value, r.to_value) <= value <= max(r.from_value, r.to_value):
            raise ParameterError(f"{name}: {value!r} is out of range; accepted {accepted}")


def check_declared(specs: ParamSpecs, values: Mapping[str, Any], prefix: str = "") -> None:
    """:func:`check_value` for each of ``values`` that ``specs`` declares (ParameterError, one line;
    the names are ``prefix + name``). A node calls it on what it declared (rclpy checked type and
    range, this adds the choices), eh-bringup on a run's values before anything starts."""
    for name, value in values.items():
        if name in specs:
            default, desc = specs[name]
            check_value(prefix + name, value, default, desc)


def dataclass_specs(prefix: str, default: Any, *, read_only: bool = False) -> ParamSpecs:
    """The parameters :func:`declare_dataclass` declares for ``default``: ``prefix + field`` ->
    (default, descriptor)."""
    hints = typing.get_type_hints(type(default))
    specs: ParamSpecs = {}
    for field in dataclasses.fields(default):
        value = getattr(default, field.name)
        if isinstance(value, tuple):
            value = list(value)
        specs[prefix + field.name] = (value, spec_descriptor(field_spec(field), hints[field.name], read_only))
    return specs


def declare_dataclass(node: Any, prefix: str, default: T, *, read_only: bool = False) -> T:
    """Declare one ROS parameter per field of the flat parameter dataclass ``default``.

    Names are ``prefix + field``; values come from the node's parameter
    overrides (YAML params file) or the defaults. Returns the validated
    dataclass (raises ParameterError naming the parameter when invalid).
    """
    values: dict[str, Any] = {}
    for name, (value, desc) in dataclass_specs(prefix, default, read_only=read_only).items():
        got = node.declare_parameter(name, value, desc).value
        values[name[len(prefix) :]] = tuple(got) if isinstance(value, list) else got
    return from_mapping(type(default), values, prefix=prefix)


def dataclass_from_parameters(cls: type[T], prefix: str, current: T, changes: dict[str, Any]) -> T:
    """``current`` with the changed ``prefix``-ed parameters applied, validated (raises ParameterError)."""
    values = dataclasses.asdict(current)  # type: ignore[call-overload]
    for name, value in changes.items():
        if name.startswith(prefix):
            field = name[len(prefix) :]
            values[field] = tuple(value) if isinstance(value, list) else value
    return from_mapping(cls, values, prefix=prefix)


_CPUS_HELP = "CPU affinity of all threads, e.g. '1' or '0,2-3' (empty: leave alone)"
ParamSpecs = dict[str, tuple[Any, ParameterDescriptor]]
"""Parameter name -> (default, descriptor), as the nodes declare them."""


def node_specs() -> ParamSpecs:
    """What every loop node declares alike: ``mode``, ``executor``, ``cpus``, ``autostart`` (the
    namespace is the node's own, from ``__ns`` or the launch file)."""
    modes = topics.TIME_MODES
    return {
        "mode": (
            "",
            descriptor(
                "time mode: lockstep (steps on the simulator's samples, sim time) or realtime (steady-clock "
                "deadlines, ROS-time stamps); empty: lockstep when use_sim_time is true, else realtime",
                choices=("", *modes),
                read_only=True,
            ),
        ),
        "autostart": (
            True,
            descriptor(
                "the console script configures and activates the node at once (false: it waits, "
                "unconfigured, for the lifecycle services, e.g. ros2 lifecycle set)",
                read_only=True,
            ),
        ),
        "executor": ("events", descriptor("rclpy executor", choices=EXECUTORS, read_only=True)),
        "cpus": (
            "",
            descriptor(
                "CPU affinity of all threads, e.g. '1' or '0,2-3' (empty: leave alone)", read_only=True
            ),
        ),
    }


def cpu_latency_specs() -> ParamSpecs:
    """``cpu_latency_us`` of the real-time nodes (controller, simulator; eh_msgs_py.runtime.latency)."""
    return {
        "cpu_latency_us": (
            0,
            descriptor(
                "real time: hold the CPUs' wake-up latency at this many us while the node runs (Linux "
                "/dev/cpu_dma_latency, as cyclictest; 0: idle CPUs poll instead of halting, -1: leave the "
                "system's); a refusal (no write access) only warns",
                low=-1,
                high=100000,
                integer=True,
                read_only=True,
            ),
        ),
    }


def lockstep_start_specs() -> ParamSpecs:
    """The lockstep start gate and exit flush of the publishing nodes (simulator, reference)."""
    return {
        "settle_s": (
            0.4,
            descriptor("lockstep: wait this long after the subscribers matched [s]", low=0.0, high=10.0),
        ),
        "startup_timeout_s": (
            30.0,
            descriptor("lockstep: give up when the subscribers did not match in this time [s]", low=0.1),
        ),
        "flush_timeout_s": (
            1.0,
            descriptor("at exit: wait this long for the last samples to be acknowledged [s]", low=0.0),
        ),
    }


def resolve_time_mode(mode: str, use_sim_time: bool, *, owns_time: bool = False) -> str:
    """The node's time mode from its ``mode`` parameter and ``use_sim_time``, the ROS convention.

    A follower (controller, reference) with ``mode`` empty runs lockstep when ``use_sim_time`` is
    true (its clock is rclpy's TimeSource on /clock), real time otherwise; ``realtime`` with
    ``use_sim_time`` is refused (real time stamps with the system clock and times with the steady
    one; a sim-time clock without a /clock publisher stays at 0). The simulator (``owns_time``)
    publishes /clock in lockstep and never follows it: ``use_sim_time`` is refused, empty is
    realtime. ParameterError with the reason.
    """
    _check_mode(mode)
    if owns_time:
        if use_sim_time:
            raise ParameterError(
                "use_sim_time: the simulator owns time (in lockstep it publishes /clock) and cannot "
                "follow it; set mode: lockstep instead"
            )
        return mode or "realtime"
    if mode == "realtime" and use_sim_time:
        raise ParameterError(
            "mode: realtime with use_sim_time: true (real time runs on the system and steady clocks); "
            "drop use_sim_time, or set mode: lockstep"
        )
    return mode or ("lockstep" if use_sim_time else "realtime")


def time_mode_of(node: Any, mode: str, *, owns_time: bool = False) -> str:
    """:func:`resolve_time_mode` with ``node``'s own ``use_sim_time`` (ROS's standard parameter)."""
    return resolve_time_mode(mode, bool(node.get_parameter("use_sim_time").value), owns_time=owns_time)


def _check_mode(mode: str) -> None:
    if mode not in ("", *topics.TIME_MODES):
        raise ParameterError(f"mode: {mode!r} is not one of {', '.join(topics.TIME_MODES)} (or empty)")


def check_node_values(values: dict[str, Any]) -> None:
    """ParameterError with the reason unless ``mode`` is a time mode (or empty: see
    :func:`resolve_time_mode`) and ``cpus`` parses."""
    _check_mode(values["mode"])
    try:
        parse_cpus(values["cpus"])
    except ValueError as err:
        raise ParameterError(str(err)) from None


__all__ = [
    "ParamSpecs",
    "RejectionCounter",
    "accepted_text",
    "check_declared",
    "check_node_values",
    "check_value",
    "cpu_latency_specs",
    "dataclass_from_parameters",
    "dataclass_specs",
    "declare_dataclass",
    "descriptor",
    "descriptor_choices",
    "lockstep_start_specs",
    "node_specs",
    "resolve_time_mode",
    "spec_descriptor",
    "time_mode_of",
]
