"""The controller's e-stop latch and plausibility checks as pure state machines (issue 29)."""

from __future__ import annotations

import pytest

from eh_controller.core.estop import EStopLatch, EStopState
from eh_controller.core.plausibility import Plausibility, PlausibilityConfig
from eh_msgs_py.params import ParameterError

PERIOD = 1e-3


def test_the_latch_holds_across_release_until_a_reset_refused_while_engaged() -> None:
    latch = EStopLatch()
    assert not latch.latched
    assert latch.state is EStopState.CLEAR
    assert latch.input(False, 0.0) is None  # a released panel at start changes nothing
    engaged = latch.input(True, 1.0)
    assert engaged is not None
    assert engaged.state is EStopState.ENGAGED
    assert latch.latched
    assert latch.since == 1.0
    assert latch.input(True, 1.1) is None  # repeats change nothing
    ok, reason = latch.reset()
    assert not ok
    assert "still engaged" in reason
    assert latch.latched
    assert latch.refused == 1
    released = latch.input(False, 2.0)
    assert released is not None
    assert released.state is EStopState.LATCHED
    assert latch.latched  # released on the panel: still latched
    assert latch.input(False, 2.1) is None
    assert latch.latched
    assert not latch.take_reset()
    ok, _ = latch.reset()
    assert ok
    assert not latch.latched
    assert latch.resets == 1
    assert latch.take_reset()
    assert not latch.take_reset()
    ok, reason = latch.reset()
    assert ok
    assert "nothing" in reason
    assert latch.resets == 1
    # Engaged again from latched-and-released: counted again.
    latch.input(True, 3.0)
    assert latch.engagements == 2


def _feed(check: Plausibility, positions: list[float], command: float, t0: float = 0.0) -> list[str]:
    return [check.observe(t0 + k * PERIOD, x, command) for k, x in enumerate(positions)]


def test_a_jump_beyond_the_velocity_limit_is_one_faulty_sample() -> None:
    check = Plausibility(PlausibilityConfig(max_velocity=1.0, jump_tolerance=1e-4))
    # 1 m/s allows 1 mm per period plus 0.1 mm: 1.05 mm passes, 1.2 mm does not.
    reasons = _feed(check, [0.0, 1.05e-3, 2.25e-3, 2.3e-3], 0.0)
    assert reasons[:2] == ["", ""]
    assert "jumped" in reasons[2]
    assert reasons[3] == ""
    assert check.jumps == 1
    # A lost sample doubles the bound: 2 ms between the stamps.
    assert check.observe(0.005, 2.3e-3 + 2.0e-3, 0.0) == ""
    # Off at 0.
    off = Plausibility(PlausibilityConfig(max_velocity=0.0))
    assert _feed(off, [0.0, 1.0], 0.0) == ["", ""]


def test_a_frozen_position_with_the_valve_open_is_a_fault_until_it_changes() -> None:
    config = PlausibilityConfig(frozen_time_s=0.02, frozen_min_command=0.002)
    check = Plausibility(config)
    reasons = _feed(check, [0.01] * 30, 0.005)
    # Bit-identical from sample 0: 20 ms later (sample 20) the fault, and it stays.
    assert all(r == "" for r in reasons[:20])
    assert all("frozen" in r for r in reasons[20:])
    assert check.frozen_total == 1
    # It stays while the reading stays identical, even with the valve closed (the safe command).
    assert "frozen" in check.observe(0.030, 0.01, 0.0)
    # The first reading that differs ends it.
    assert check.observe(0.031, 0.0100001, 0.0) == ""


def test_a_repeated_reading_with_the_valve_closed_or_a_short_repeat_is_no_fault() -> None:
    check = Plausibility(PlausibilityConfig(frozen_time_s=0.02, frozen_min_command=0.002))
    assert all(r == "" for r in _feed(check, [0.01] * 100, 0.001))  # valve below the threshold
    check = Plausibility(PlausibilityConfig(frozen_time_s=0.02, frozen_min_command=0.002))
    # Open only now and then: the stretch starts again each time the valve closes.
    for k in range(100):
        u = 0.005 if k % 15 else 0.0
        assert check.observe(k * PERIOD, 0.01, u) == ""
    # 19 ms of identical readings, then a change: no fault.
    check = Plausibility(PlausibilityConfig(frozen_time_s=0.02, frozen_min_command=0.002))
    assert all(r == "" for r in _feed(check, [0.01] * 20 + [0.011], 0.005))
    off = Plausibility(PlausibilityConfig(frozen_time_s=0.0))
    assert all(r == "" for r in _feed(off, [0.01] * 100, 0.02))


def test_a_resent_sample_keeps_the_verdict_and_an_older_one_starts_afresh() -> None:
    check = Plausibility(PlausibilityConfig(max_velocity=1.0))
    check.observe(0.0, 0.0, 0.0)
    reason = check.observe(0.001, 0.01, 0.0)
    assert "jumped" in reason
    assert check.observe(0.001, 0.01, 0.0) == reason  # lockstep re-send of the same sample
    assert check.jumps == 1
    assert check.observe(0.0005, 0.5, 0.0) == ""  # a clock step back: no jump measured across it


def test_settings_are_validated() -> None:
    with pytest.raises(ParameterError):
        PlausibilityConfig(max_velocity=-1.0)
    with pytest.raises(ParameterError):
        PlausibilityConfig(frozen_time_s=-0.1)


def test_the_simulator_fault_freezes_or_offsets_the_reading_in_its_window() -> None:
    from eh_plant_sim.faults import PistonSensorFault, SensorFaultConfig

    freeze = PistonSensorFault(SensorFaultConfig(kind="freeze", start_s=0.002, duration_s=0.002))
    out = [freeze.apply(k * PERIOD, 0.1 * k) for k in range(6)]
    assert out == [0.0, 0.1, 0.2, 0.2, 0.4, 0.5]
    jump = PistonSensorFault(SensorFaultConfig(kind="jump", start_s=0.001, duration_s=0.001, jump_m=0.01))
    assert [jump.apply(k * PERIOD, 0.0) for k in range(3)] == [0.0, 0.01, 0.0]
    with pytest.raises(ParameterError):
        SensorFaultConfig(kind="melt")
