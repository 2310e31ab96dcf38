"""The envelope's pure core, the URDF parsing and the plant's end stops (no ROS)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from eh_controller.core.envelope import (
    Envelope,
    EnvelopeConfig,
    EnvelopeState,
    blend_reference,
    shape_reference,
)
from eh_msgs_py.params import ParameterError
from eh_msgs_py.robot_description import JointLimits, parse_robot_description, read_robot_description
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import EndStops, SimulationConfig, SimulationPlant

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "src" / "eh_bringup" / "urdf" / "eh_rig.urdf"
LIMITS = JointLimits()


def test_the_shipped_urdf_is_the_default_cylinder() -> None:
    assert parse_robot_description(read_robot_description(URDF)) == JointLimits()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('type="prismatic"', 'type="revolute"'), "expected prismatic"),
        (('name="piston"', 'name="rod"'), "no joint 'piston'"),
        (('soft_upper_limit="0.070"', 'soft_upper_limit="0.080"'), "inside the end stops"),
        (("<robot", "<robbot"), "not a valid URDF"),
    ],
)
def test_a_urdf_without_usable_piston_limits_is_refused_in_one_line(
    change: tuple[str, str], message: str
) -> None:
    text = URDF.read_text(encoding="utf-8").replace(*change)
    with pytest.raises(ParameterError, match=message) as err:
        parse_robot_description(text)
    assert "\n" not in str(err.value)


def _chen_like(t: float, amplitude: float) -> ReferenceSample:
    """A smooth test reference with exact derivatives: amplitude sin(7 t) + 0.3 amplitude sin(19 t)."""
    values = []
    for k in range(5):
        d = amplitude * (7.0**k) * math.sin(7.0 * t + k * math.pi / 2)
        d += 0.3 * amplitude * (19.0**k) * math.sin(19.0 * t + k * math.pi / 2)
        values.append(d)
    return ReferenceSample(t, *values)


def test_a_reference_inside_the_band_is_passed_on_untouched() -> None:
    sample = ReferenceSample(0.0, LIMITS.soft_upper - 0.0151, 1.0, 2.0, 3.0, 4.0)
    assert shape_reference(sample, LIMITS, 0.015) is sample


def test_the_shaped_reference_stays_inside_and_its_derivatives_are_consistent() -> None:
    """Each shaped derivative is the central difference of the one below it (chain rule right)."""
    h = 1e-6
    worst = [0.0] * 4
    for t in np.linspace(0.0, 1.0, 400):
        shaped = shape_reference(_chen_like(t, 0.09), LIMITS, 0.015)
        assert LIMITS.soft_lower < shaped.r < LIMITS.soft_upper
        ahead = shape_reference(_chen_like(t + h, 0.09), LIMITS, 0.015)
        back = shape_reference(_chen_like(t - h, 0.09), LIMITS, 0.015)
        lower = ("r", "r_d1", "r_d2", "r_d3")
        upper = ("r_d1", "r_d2", "r_d3", "r_d4")
        for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
            difference = (getattr(ahead, lo) - getattr(back, lo)) / (2 * h)
            scale = max(abs(getattr(shaped, hi)), 1.0)
            worst[i] = max(worst[i], abs(difference - getattr(shaped, hi)) / scale)
    assert max(worst) < 1e-4, worst


def test_the_resume_blend_starts_at_rest_at_the_piston_and_ends_on_the_reference() -> None:
    reference = ReferenceSample(0.0, 0.03, 0.5, 2.0, 10.0, 100.0)
    start = blend_reference(reference, 0.06, 0.0, 0.5)
    assert (start.r, start.r_d1, start.r_d2, start.r_d3, start.r_d4) == (0.06, 0.0, 0.0, 0.0, 0.0)
    assert blend_reference(reference, 0.06, 0.5, 0.5) is reference


def _measurement(t: float, x1: float, x2: float) -> Measurement:
    return Measurement(t, x1, x2, 0.0, 0.0)


def test_limit_is_entered_beyond_a_soft_limit_brakes_inwards_and_resumes_once_inside() -> None:
    envelope = Envelope(LIMITS, EnvelopeConfig(hold_time=0.1), u_max=0.02)
    inside = ReferenceSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert envelope.step(_measurement(0.0, 0.06, 0.5), inside, 1e-3).reference is inside
    decision = envelope.step(_measurement(0.001, 0.0705, 0.0), inside, 1e-3)  # at rest: position only
    assert envelope.state is EnvelopeState.LIMIT
    assert decision.reference is None
    assert "soft upper limit" in decision.event
    assert decision.u < 0.0, "the braking command must push back inside"
    # Still beyond, or not yet hold_time in LIMIT: it stays.
    assert envelope.step(_measurement(0.05, 0.069, 0.0), inside, 1e-3).reference is None
    resumed = envelope.step(_measurement(0.2, 0.068, 0.0), inside, 1e-3)
    assert envelope.state.value == "tracking"
    assert resumed.reset
    assert resumed.reference is not None
    assert resumed.reference.r == pytest.approx(0.068)
    assert envelope.limit_entries == 1
    assert envelope.limit_time_s == pytest.approx(2e-3)


def test_limit_is_entered_beyond_the_velocity_limit_and_holds_where_it_tripped() -> None:
    envelope = Envelope(LIMITS, EnvelopeConfig(), u_max=0.02)
    inside = ReferenceSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    decision = envelope.step(_measurement(0.0, 0.01, -2.5), inside, 1e-3)
    assert decision.reference is None
    assert "velocity limit" in decision.event
    assert decision.u > 0.0, "moving down too fast: the brake pushes up"


def test_limit_waits_for_the_reference_to_come_back_inside() -> None:
    envelope = Envelope(LIMITS, EnvelopeConfig(hold_time=0.0), u_max=0.02)
    outside = ReferenceSample(0.0, 0.09, 0.0, 0.0, 0.0, 0.0)
    envelope.step(_measurement(0.0, 0.071, 0.0), outside, 1e-3)
    assert envelope.step(_measurement(1.0, 0.068, 0.0), outside, 1e-3).reference is None
    inside = ReferenceSample(1.001, 0.05, 0.0, 0.0, 0.0, 0.0)
    assert envelope.step(_measurement(1.001, 0.068, 0.0), inside, 1e-3).reference is not None


def test_disabled_the_envelope_passes_everything_through() -> None:
    envelope = Envelope(LIMITS, EnvelopeConfig(enabled=False))
    outside = ReferenceSample(0.0, 0.2, 0.0, 0.0, 0.0, 0.0)
    assert envelope.step(_measurement(0.0, 0.1, 3.0), outside, 1e-3).reference is outside
    assert envelope.state is EnvelopeState.TRACKING
    assert envelope.max_position == 0.1


def test_the_plant_stops_at_its_end_stop_and_is_unchanged_inside() -> None:
    config = SimulationConfig()
    with_stops = SimulationPlant(config)
    without = SimulationPlant(config, EndStops(enabled=False))
    for _ in range(200):  # inside the stroke: bit for bit the same
        assert np.array_equal(with_stops.step(0.002), without.step(0.002))
    states = [with_stops.step(0.01) for _ in range(400)]
    x1 = np.array([s[0] for s in states])
    assert x1.max() < EndStops().upper + 0.5e-3, "the piston went through the end stop"
    assert abs(states[-1][1]) < 0.01, "the piston should rest at the stop"
    free = np.array([without.step(0.01)[0] for _ in range(400)])
    assert free.max() > EndStops().upper + 0.05


def test_the_report_s_envelope_section_has_the_estop_events_and_the_closest_approach() -> None:
    from eh_bag.report import envelope_from
    from eh_msgs_py import diagnostics as diag

    values = {
        diag.KEY_ENVELOPE: "tracking",
        diag.KEY_LIMITS_SOURCE: "robot_description topic",
        diag.KEY_LIMIT_TIME_TOTAL: "1.5",
        diag.KEY_LIMIT_ENTRIES_TOTAL: "3",
        diag.KEY_SPEED_MAX: "1.2",
        diag.KEY_ESTOP: "clear",
        diag.KEY_ESTOP_ENGAGED_TOTAL: "2",
        diag.KEY_ESTOP_RESETS_TOTAL: "1",
        **dict(zip(diag.ENVELOPE_LIMIT_KEYS, ("-0.075", "0.075", "-0.07", "0.07", "2.0"), strict=True)),
    }
    last = diag.StatusReport(diag.CONTROLLER_STATUS, diag.OK, "tracking", values)
    env = envelope_from(last, -0.0705, 0.069)
    assert env["estop_engagements"] == 2.0
    assert env["estop_resets"] == 1.0
    assert env["limit_entries"] == 3.0
    assert env["lower_stop_clearance_m"] == pytest.approx(0.0045)
    assert env["upper_stop_clearance_m"] == pytest.approx(0.006)
    assert envelope_from(None, 0.0, 0.0) == {}
