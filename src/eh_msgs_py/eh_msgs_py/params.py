"""Validated, frozen parameter dataclasses loaded from and saved to YAML.

Every package of the stack describes its parameters as a frozen dataclass
whose fields carry a :func:`spec` (unit, accepted range, description). This
module gives them one behaviour:

- construction validates every field (type, finiteness, range) and raises
  :class:`ParameterError` naming the parameter and the accepted range;
- :func:`load_yaml` / :func:`from_mapping` reject missing and unknown keys
  (a typo in a YAML file must not silently fall back to a default);
- nested parameter dataclasses map to nested YAML mappings.

Pure Python (no rclpy): cores and nodes both use it.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ParameterError(ValueError):
    """A parameter is missing, unknown, of the wrong type or out of range.

    The message names the parameter (dotted path for nested sections) and
    what is accepted, so that command-line tools can print it as one line.
    """


@dataclasses.dataclass(frozen=True)
class Spec:
    """Unit, range and description of one parameter field."""

    unit: str = "-"
    description: str = ""
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] | None = None

    def range_text(self) -> str:
        """Human-readable accepted range, e.g. ``(0, inf) kg``."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "[" if self.low is not None and self.low_inclusive else "("
        right = "]" if self.high is not None and self.high_inclusive else ")"
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{left}{lo}, {hi}{right}{unit}"


def spec(
    default: Any,
    *,
    unit: str = "-",
    description: str = "",
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with a default and a :class:`Spec` in its metadata.

    ``low``/``high`` bound numeric fields (inclusive unless told otherwise);
    ``choices`` restricts a string field.
    """
    meta = Spec(unit, description, low, high, low_inclusive, high_inclusive, choices)
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        return dataclasses.field(default_factory=lambda: default, metadata={"spec": meta})
    return dataclasses.field(default=default, metadata={"spec": meta})


def field_spec(field: dataclasses.Field[Any]) -> Spec:
    """The :class:`Spec` of a field (an empty one if none was given)."""
    meta = field.metadata.get("spec")
    return meta if isinstance(meta, Spec) else Spec()


def _check_number(name: str, value: Any, sp: Spec, is_int: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if is_int else "a number"
        raise ParameterError(f"{name}: expected {kind}, got {value!r}; accepted {sp.range_text()}")
    if is_int and not isinstance(value, int):
        raise ParameterError(f"{name}: expected an integer, got {value!r}; accepted {sp.range_text()}")
    if not math.isfinite(value):
        raise ParameterError(f"{name}: {value!r} is not finite; accepted {sp.range_text()}")
    too_low = sp.low is not None and (value < sp.low if sp.low_inclusive else value <= sp.low)
    too_high = sp.high is not None and (value > sp.high if sp.high_inclusive else value >= sp.high)
    if too_low or too_high:
        raise ParameterError(f"{name}: {value!r} is out of range; accepted {sp.range_text()}")


def validate_fields(obj: Any, prefix: str = "") -> None:
    """Check every field of a parameter dataclass against its spec.

    Call from ``__post_init__``. Nested dataclasses validate themselves on
    construction, so they are only type-checked here.
    """
    hints = typing.get_type_hints(type(obj))
    for field in dataclasses.fields(obj):
        name = prefix + field.name
        value = getattr(obj, field.name)
        sp = field_spec(field)
        hint = hints.get(field.name)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            if not isinstance(value, hint):
                raise ParameterError(f"{name}: expected a {hint.__name__} section")
            continue
        if hint is bool:
            if not isinstance(value, bool):
                raise ParameterError(f"{name}: expected true or false, got {value!r}")
        elif hint is int:
            _check_number(name, value, sp, is_int=True)
        elif hint is float:
            _check_number(name, value, sp, is_int=False)
        elif hint is str:
            if not isinstance(value, str):
                raise ParameterError(f"{name}: expected a string, got {value!r}")
            if sp.choices is not None and value not in sp.choices:
                raise ParameterError(f"{name}: {value!r} is not accepted; accepted {sp.range_text()}")
        elif typing.get_origin(hint) is tuple:
            if not isinstance(value, tuple):
                raise ParameterError(f"{name}: expected a list, got {value!r}")
            for i, item in enumerate(value):
                _check_number(f"{name}[{i}]", item, sp, is_int=False)


def _coerce(hint: Any, value: Any, name: str) -> Any:
    """Convert a YAML value to the field's type where that is lossless."""
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if not isinstance(value, Mapping):
            raise ParameterError(f"{name}: expected a mapping (section {hint.__name__})")
        return from_mapping(hint, value, prefix=name + ".")
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if typing.get_origin(hint) is tuple and isinstance(value, list):
        return tuple(float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value)
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], *, prefix: str = "", partial: bool = False) -> T:
    """Build ``cls`` from a mapping, rejecting unknown and (unless ``partial``) missing keys."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ParameterError(f"{prefix}{unknown[0]}: unknown parameter; known: {', '.join(sorted(fields))}")
    if not partial:
        missing = sorted(set(fields) - set(data))
        if missing:
            raise ParameterError(f"{prefix}{missing[0]}: missing parameter")
    hints = typing.get_type_hints(cls)
    kwargs = {key: _coerce(hints[key], value, prefix + key) for key, value in data.items()}
    try:
        return cls(**kwargs)
    except ParameterError as err:
        if prefix and not str(err).startswith(prefix):
            raise ParameterError(prefix + str(err)) from None
        raise


def to_mapping(obj: Any) -> dict[str, Any]:
    """A plain-dict view of a parameter dataclass (tuples become lists)."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if dataclasses.is_dataclass(value):
            out[field.name] = to_mapping(value)
        elif isinstance(value, tuple):
            out[field.name] = list(value)
        else:
            out[field.name] = value
    return out


def replace(obj: T, **changes: Any) -> T:
    """``dataclasses.replace`` that validates (construction re-runs the checks)."""
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]


def yaml_error_text(err: yaml.YAMLError) -> str:
    """A YAML error in one line: the problem and where (``expected ',' or '}' at line 1, column 8``)."""
    problem = getattr(err, "problem", None)
    mark = getattr(err, "problem_mark", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return " ".join(str(err).split())


def load_yaml(cls: type[T], path: str | Path, *, section: str | None = None, partial: bool = False) -> T:
    """Load ``cls`` from a YAML file (optionally from one top-level section).

    Raises :class:`ParameterError` with the file name for every user error:
    missing file, YAML syntax, missing/unknown/out-of-range parameter.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError(f"{path}: cannot read ({err.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ParameterError(f"{path}: invalid YAML ({yaml_error_text(err)})") from None
    if section is not None:
        if not isinstance(data, Mapping) or section not in data:
            raise ParameterError(f"{path}: no section {section!r}")
        data = data[section]
    if not isinstance(data, Mapping):
        raise ParameterError(f"{path}: expected a mapping of parameters")
    try:
        return from_mapping(cls, data, partial=partial)
    except ParameterError as err:
        raise ParameterError(f"{path}: {err}") from None


def save_yaml(obj: Any, path: str | Path) -> None:
    """Write a parameter dataclass as YAML (the format :func:`load_yaml` reads)."""
    Path(path).write_text(yaml.safe_dump(to_mapping(obj), sort_keys=False), encoding="utf-8")


def describe(cls: type[Any], prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(name, unit, range, description) for every field, nested sections flattened."""
    rows: list[tuple[str, str, str, str]] = []
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        hint = hints[field.name]
        if dataclasses.is_dataclass(hint) and isinstance(hint, type):
            rows.extend(describe(hint, prefix + field.name + "."))
            continue
        sp = field_spec(field)
        rows.append((prefix + field.name, sp.unit, sp.range_text(), sp.description))
    return rows


STANDARD_PARAMETERS = ("use_sim_time", "start_type_description_service")
"""Parameters every rclpy node declares itself."""
STANDARD_PARAMETER_PREFIXES = ("qos_overrides.",)
"""Parameter names rclpy reads for publishers and subscriptions (``qos_overrides./topic.publisher.depth``)."""


def flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested mapping of parameters (as a ROS params file nests them) with dotted names."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = prefix + str(key)
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def unknown_parameters(given: typing.Iterable[str], declared: typing.Iterable[str]) -> list[str]:
    """The names in ``given`` that are neither ``declared`` nor standard (use_sim_time, qos_overrides.*)."""
    known = set(declared) | set(STANDARD_PARAMETERS)
    return sorted(
        name for name in set(given) if name not in known and not name.startswith(STANDARD_PARAMETER_PREFIXES)
    )


def check_known_parameters(node: str, given: typing.Iterable[str], declared: typing.Iterable[str]) -> None:
    """ParameterError (one line, naming node and parameter) unless every name in ``given`` is known.

    rclpy ignores an override of a parameter that the node never declares
    (``allow_undeclared_parameters=False`` only refuses setting it later), so
    a typo in a params file or on the command line would leave the default
    in force without a word. The nodes and eh-bringup refuse it instead.
    """
    names = sorted(set(declared))
    unknown = unknown_parameters(given, names)
    if not unknown:
        return
    close = [match for name in unknown for match in difflib.get_close_matches(name, names, n=1)]
    noun = "parameter" if len(unknown) == 1 else "parameters"
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise ParameterError(
        f"unknown {noun} {', '.join(f'{node}.{name}' for name in unknown)} (not declared by {node}{hint})"
    )


__all__ = [
    "STANDARD_PARAMETERS",
    "STANDARD_PARAMETER_PREFIXES",
    "ParameterError",
    "Spec",
    "check_known_parameters",
    "describe",
    "field_spec",
    "flatten",
    "from_mapping",
    "load_yaml",
    "replace",
    "save_yaml",
    "spec",
    "to_mapping",
    "unknown_parameters",
    "validate_fields",
    "yaml_error_text",
]
