"""The shared parameter loader: validation, strict YAML, round trip."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from eh_msgs_py.params import (
    ParameterError,
    describe,
    load_yaml,
    replace,
    save_yaml,
    spec,
    validate_fields,
)


@dataclass(frozen=True)
class Inner:
    gain: float = spec(2.0, unit="1/s", low=0.0, low_inclusive=False, description="a positive gain")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class Outer:
    mass: float = spec(24.0, unit="kg", low=0.0, low_inclusive=False)
    mode: str = spec("a", choices=("a", "b"))
    enabled: bool = spec(True)
    count: int = spec(3, low=1, high=10)
    freqs: tuple[float, ...] = spec((1.0, 2.0), unit="Hz", low=0.0)
    inner: Inner = spec(Inner())

    def __post_init__(self) -> None:
        validate_fields(self)


def test_defaults_validate_and_round_trip(tmp_path: Path) -> None:
    value = Outer()
    path = tmp_path / "p.yaml"
    save_yaml(replace(value, mass=30, count=4), path)
    loaded = load_yaml(Outer, path)
    assert loaded == Outer(mass=30.0, count=4)
    assert isinstance(loaded.mass, float)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"mass": -1.0}, "mass: -1.0 is out of range; accepted (0, inf) kg"),
        ({"mass": 0.0}, "mass: 0.0 is out of range"),
        ({"mass": float("nan")}, "mass: nan is not finite"),
        ({"mode": "c"}, "mode: 'c' is not accepted; accepted one of a, b"),
        ({"count": 11}, "count: 11 is out of range; accepted [1, 10]"),
        ({"count": 2.5}, "count: expected an integer"),
        ({"enabled": 1}, "enabled: expected true or false"),
        ({"freqs": (1.0, -2.0)}, "freqs[1]: -2.0 is out of range"),
    ],
)
def test_construction_rejects_with_parameter_and_range(kwargs: dict[str, object], fragment: str) -> None:
    with pytest.raises(ParameterError) as err:
        Outer(**kwargs)  # type: ignore[arg-type]
    assert fragment in str(err.value)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("mass: 24\nmode: a\nenabled: true\ncount: 3\nfreqs: [1]\n", "inner: missing parameter"),
        (
            "mass: 24\nmode: a\nenabled: true\ncount: 3\nfreqs: [1]\ninner: {gain: 1}\nmas: 3\n",
            "mas: unknown parameter",
        ),
        (
            "mass: 24\nmode: a\nenabled: true\ncount: 3\nfreqs: [1]\ninner: {gain: -1}\n",
            "inner.gain: -1.0 is out of range; accepted (0, inf) 1/s",
        ),
        ("mass: [24\n", "invalid YAML"),
        ("- 1\n- 2\n", "expected a mapping"),
    ],
)
def test_yaml_rejects_missing_unknown_and_out_of_range(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_yaml(Outer, path)
    assert fragment in str(err.value)
    assert str(path) in str(err.value)


def test_missing_file_is_a_parameter_error(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="cannot read"):
        load_yaml(Outer, tmp_path / "absent.yaml")


def test_partial_load_keeps_defaults(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("count: 7\n", encoding="utf-8")
    assert load_yaml(Outer, path, partial=True) == Outer(count=7)


def test_describe_lists_nested_fields_with_units() -> None:
    rows = {name: (unit, rng) for name, unit, rng, _ in describe(Outer)}
    assert rows["inner.gain"] == ("1/s", "(0, inf) 1/s")
    assert rows["mass"][0] == "kg"
