"""bench.loop's variant names: layout, optional preset, optional reference rate, optional CPU hog."""

from __future__ import annotations

import pytest

from eh_bringup.bench.loop import Variant, parse_variant


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("default", Variant("default", "composed", None, False)),
        ("driver-hog", Variant("driver-hog", "driver", None, True)),
        ("default-ref100", Variant("default-ref100", "composed", None, False, 100.0)),
        ("driver-tuned-ref100-hog", Variant("driver-tuned-ref100-hog", "driver", "tuned", True, 100.0)),
        ("default-nolat", Variant("default-nolat", "composed", None, False, None, hold_latency=False)),
        ("driver-nolat-hog", Variant("driver-nolat-hog", "driver", None, True, None, hold_latency=False)),
        ("driver-nostall", Variant("driver-nostall", "driver", None, False, None, own_stalls=False)),
        ("default-recproc", Variant("default-recproc", "composed", None, False, recorder_process=True)),
        (
            "default-recproc-hog",
            Variant("default-recproc-hog", "composed", None, True, recorder_process=True),
        ),
        (
            "default-tuned-nostall-nolat-hog",
            Variant("default-tuned-nostall-nolat-hog", "composed", "tuned", True, None, False, False),
        ),
    ],
)
def test_variant_names(name: str, expected: Variant) -> None:
    assert parse_variant(name) == expected


@pytest.mark.parametrize(
    "name",
    [
        "composed",
        "default-ref100-tuned",
        "default-fast",
        "driver-hog-tuned",
        "default-hog-nolat",
        "driver-nolat-nostall",
        "default-hog-recproc",
    ],
)
def test_bad_variant_names_are_refused(name: str) -> None:
    with pytest.raises(ValueError, match="variant"):
        parse_variant(name)


def test_nolat_turns_the_cpu_latency_request_off_on_controller_and_simulator() -> None:
    from eh_bringup.bench.loop import node_params

    assert node_params(parse_variant("default")) == {}
    params = node_params(parse_variant("driver-nolat"))
    assert params == {"controller_node": {"cpu_latency_us": -1}, "plant_sim_node": {"cpu_latency_us": -1}}


def test_nostall_sets_own_stall_after_s_0_on_the_controller() -> None:
    from eh_bringup.bench.loop import node_params

    assert node_params(parse_variant("driver-nostall")) == {"controller_node": {"own_stall_after_s": 0.0}}
    assert node_params(parse_variant("driver-nostall-nolat"))["controller_node"] == {
        "cpu_latency_us": -1,
        "own_stall_after_s": 0.0,
    }
