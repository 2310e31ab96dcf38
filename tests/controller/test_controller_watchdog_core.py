"""The controller's watchdog state machine (eh_controller.core.watchdog) on plain numbers, no rclpy.

One test per transition: init -> running, running -> fault for each cause,
the stale recheck deferred then cleared or confirmed, a brief fault resumed
with the integrators held, a long fault through ``recovery_ticks`` good
ticks to the reset, a fault during the recovery, and the counters that
/diagnostics reports. The node on top of it is tested in
tests/controller/test_controller_watchdog.py and, end to end, in tests/system/test_ros_realtime.py.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from typing import Any

import pytest

from eh_controller.core.watchdog import Action, Decision, Event, State, Watchdog, WatchdogConfig
from eh_msgs_py.params import ParameterError

STALE = 0.01
RESET_AFTER = 0.2
RECOVERY = 3
INPUTS = ("joint_states", "load_pressure", "spool", "reference")
NO_REJECTIONS: dict[str, object] = {}


def stamps(t: float, **others: float | None) -> dict[str, float | None]:
    """All four inputs stamped ``t`` [s], except those named (None: no sample yet)."""
    out: dict[str, float | None] = dict.fromkeys(INPUTS, t)
    out.update(others)
    return out


def make(recheck: bool = False, **changes: Any) -> Watchdog:
    # The reference on the sensors' timeout unless a test says otherwise: the transitions are the same.
    config = WatchdogConfig(
        stale_timeout_s=STALE, recovery_ticks=RECOVERY, reset_after_s=RESET_AFTER, reference_timeout_s=STALE
    )
    return Watchdog(dataclasses.replace(config, stale_recheck=recheck, **changes))


def tick(
    wd: Watchdog,
    now: float,
    inputs: dict[str, float | None] | None = None,
    invalid: dict[str, object] | None = None,
    law_ok: bool = True,
    law_reason: str = "",
) -> tuple[Decision, Decision]:
    """One tick as the node runs it: (the tick's decision, the final one after the law's step if any).

    By default the data is fresh (stamped ``now``) and the law's step good.
    """
    first = wd.tick(now, stamps(now) if inputs is None else inputs, invalid or NO_REJECTIONS)
    if first.action is Action.STEP:
        return first, wd.law_result(now, law_ok, law_reason)
    return first, first


def counts(wd: Watchdog) -> tuple[str, int, int, int, int]:
    """(state, faults_total, safe_ticks, stale_rechecks, stale_cleared)."""
    return (wd.state, wd.faults_total, wd.safe_ticks, wd.stale_rechecks, wd.stale_cleared)


def running(recheck: bool = False, t: float = 1.0, **changes: Any) -> Watchdog:
    """A watchdog after one good tick at ``t``."""
    wd = make(recheck, **changes)
    tick(wd, t)
    assert wd.state is State.RUNNING
    return wd


def in_long_fault(t_fault: float = 1.0) -> Watchdog:
    """Running, then a stale fault at ``t_fault`` (recheck off); the law held."""
    wd = running(t=t_fault - 0.001)
    _, final = tick(wd, t_fault, stamps(t_fault - 2 * STALE))
    assert final.action is Action.SAFE
    assert wd.state is State.FAULT
    return wd


# --- init ------------------------------------------------------------------------------------------


def test_init_waits_for_data_with_the_safe_command_and_counts_no_fault() -> None:
    wd = make()
    assert (wd.state, wd.reason) == (State.INIT, "waiting for data")
    first, _ = tick(wd, 1.0, stamps(1.0, joint_states=None))
    assert first.action is Action.SAFE
    assert first.reason == "no joint_states yet"
    # Nothing to hold before the first step, no measurement to stamp with, nothing to log.
    assert not first.hold
    assert not first.data_good
    assert first.event is None
    assert counts(wd) == ("init", 0, 1, 0, 0)
    tick(wd, 1.001, stamps(1.001, reference=None))
    assert wd.reason == "no reference yet"
    assert counts(wd) == ("init", 0, 2, 0, 0)


def test_init_to_running_at_the_first_good_step() -> None:
    wd = make()
    tick(wd, 1.0, stamps(1.0, spool=None))
    first, final = tick(wd, 1.001)
    assert (first.action, first.reset, first.event, first.data_good) == (Action.STEP, False, None, True)
    assert final.action is Action.COMMAND
    assert (wd.state, wd.reason) == (State.RUNNING, "")
    assert counts(wd) == ("running", 0, 1, 0, 0)


def test_init_stays_init_when_the_law_falls_back_or_the_data_is_stale_or_invalid() -> None:
    wd = make(recheck=True)
    _, final = tick(wd, 1.0, law_ok=False, law_reason="no engagement yet")
    assert final.action is Action.SAFE
    assert final.reason == "law fell back: no engagement yet"
    assert not final.hold
    assert final.data_good
    # A stale sample before the first good step is not deferred (the recheck is for a running loop).
    first, _ = tick(wd, 1.0, stamps(1.0 - 2 * STALE))
    assert first.action is Action.SAFE
    first, _ = tick(wd, 1.0, invalid={"spool": "position out of range"})
    assert first.reason == "invalid spool: position out of range"
    assert counts(wd) == ("init", 0, 3, 0, 0)


# --- the check ---------------------------------------------------------------------------------------


def test_check_names_invalid_then_missing_then_stale_and_changes_nothing() -> None:
    wd = make()
    bad = stamps(1.0, load_pressure=None, reference=1.0 - 0.011)
    assert wd.check(1.0, bad, {"spool": "nan"}) == "invalid spool: nan"
    assert wd.check(1.0, bad, NO_REJECTIONS) == "no load_pressure yet"
    assert wd.check(1.0, stamps(1.0, reference=0.989), NO_REJECTIONS) == (
        "reference stale: 11.0 ms old > 10.0 ms"
    )
    # A sample stamped ahead of the clock (negative age) is fresh; the stamp window is the parsers' job.
    assert wd.check(1.0, stamps(1.0 + 0.5), NO_REJECTIONS) == ""
    assert wd.check(1.0, stamps(1.0 - 0.010001), NO_REJECTIONS).startswith("joint_states stale: ")
    assert counts(wd) == ("init", 0, 0, 0, 0)
    assert wd.reason == "waiting for data"


def test_the_stale_bound_is_stale_timeout_s_exactly() -> None:
    # Binary-exact numbers: an age of exactly stale_timeout_s is not stale.
    wd = make(stale_timeout_s=0.25, reference_timeout_s=0.25)
    assert wd.check(1.0, stamps(0.75), NO_REJECTIONS) == ""
    assert wd.check(1.0, stamps(0.74), NO_REJECTIONS) == "joint_states stale: 260.0 ms old > 250.0 ms"


# --- running -> fault ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("inputs", "invalid", "reason"),
    [
        (stamps(2.0), {"joint_states": "velocity not finite"}, "invalid joint_states: velocity not finite"),
        (stamps(2.0, load_pressure=2.0 - 0.015), None, "load_pressure stale: 15.0 ms old > 10.0 ms"),
        (stamps(2.0, spool=None), None, "no spool yet"),
    ],
    ids=["invalid", "stale", "missing"],
)
def test_running_to_fault_on_bad_data_holds_the_law_and_counts_one_fault(
    inputs: dict[str, float | None], invalid: dict[str, object] | None, reason: str
) -> None:
    wd = running(t=1.999)
    first, _ = tick(wd, 2.0, inputs, invalid)
    assert first.action is Action.SAFE
    assert first.reason == reason
    assert first.hold
    assert not first.data_good
    assert first.event is Event.FAULT
    assert first.note == f"safe command: {reason}"
    assert (wd.state, wd.reason, wd.fault_since) == (State.FAULT, reason, 2.0)
    assert counts(wd) == ("fault", 1, 1, 0, 0)
    # The next bad tick is the same fault: held again, not counted or logged again.
    again, _ = tick(wd, 2.001, inputs, invalid)
    assert (again.action, again.hold, again.event) == (Action.SAFE, True, None)
    assert (wd.fault_since, counts(wd)) == (2.0, ("fault", 1, 2, 0, 0))


@pytest.mark.parametrize(
    ("law_reason", "reason"),
    [("", "law fell back: non-finite command"), ("observer diverged", "law fell back: observer diverged")],
)
def test_running_to_fault_when_the_law_falls_back_does_not_hold_again(law_reason: str, reason: str) -> None:
    wd = running(t=1.999)
    first, final = tick(wd, 2.0, law_ok=False, law_reason=law_reason)
    assert first.action is Action.STEP
    assert final.action is Action.SAFE
    assert final.reason == reason
    # The law stepped and held its integrators itself; the data was good (a measurement to log).
    assert not final.hold
    assert final.data_good
    assert final.event is Event.FAULT
    assert (wd.fault_since, counts(wd)) == (2.0, ("fault", 1, 1, 0, 0))


# --- the stale recheck -------------------------------------------------------------------------------


def test_a_stale_sample_is_deferred_once_then_cleared_by_fresh_data() -> None:
    wd = running(recheck=True, t=1.0)
    first, _ = tick(wd, 1.011, stamps(1.0))
    # Nothing published, no fault, no safe tick: the plant holds the last command one more period.
    assert first.action is Action.DEFER
    assert wd.stale_pending
    assert counts(wd) == ("running", 0, 0, 1, 0)
    first, final = tick(wd, 1.012, stamps(1.0115))
    assert (first.action, final.action) == (Action.STEP, Action.COMMAND)
    assert not wd.stale_pending
    assert counts(wd) == ("running", 0, 0, 1, 1)


def test_a_stale_sample_still_stale_at_the_recheck_is_the_fault() -> None:
    wd = running(recheck=True, t=1.0)
    tick(wd, 1.011, stamps(1.0))
    first, _ = tick(wd, 1.012, stamps(1.0))
    assert first.action is Action.SAFE
    assert first.hold
    assert first.event is Event.FAULT
    # The fault starts at the confirming check.
    assert wd.fault_since == 1.012
    assert not wd.stale_pending
    assert counts(wd) == ("fault", 1, 1, 1, 0)
    # In fault a stale sample is not deferred again.
    again, _ = tick(wd, 1.013, stamps(1.0))
    assert again.action is Action.SAFE
    assert counts(wd) == ("fault", 1, 2, 1, 0)


def test_another_topic_turning_stale_at_the_recheck_is_not_deferred_twice() -> None:
    wd = running(recheck=True, t=1.0)
    tick(wd, 1.011, stamps(1.0011, joint_states=1.0))
    first, _ = tick(wd, 1.012, stamps(1.012, spool=1.0011))
    assert first.action is Action.SAFE
    assert first.reason == "spool stale: 10.9 ms old > 10.0 ms"
    assert counts(wd) == ("fault", 1, 1, 1, 0)


def test_an_invalid_sample_during_the_recheck_is_the_fault_at_once() -> None:
    wd = running(recheck=True, t=1.0)
    tick(wd, 1.011, stamps(1.0))
    first, _ = tick(wd, 1.012, stamps(1.012), {"reference": "not finite"})
    assert first.reason == "invalid reference: not finite"
    assert not wd.stale_pending
    assert counts(wd) == ("fault", 1, 1, 1, 0)


@pytest.mark.parametrize(
    ("inputs", "invalid"), [(stamps(1.0), None), (stamps(1.011), {"spool": "nan"})], ids=["stale", "invalid"]
)
def test_without_the_recheck_the_first_bad_check_is_the_fault(
    inputs: dict[str, float | None], invalid: dict[str, object] | None
) -> None:
    wd = running(recheck=False, t=1.0)
    first, _ = tick(wd, 1.011, inputs, invalid)
    assert first.action is Action.SAFE
    assert counts(wd) == ("fault", 1, 1, 0, 0)


# --- recovery --------------------------------------------------------------------------------------


def test_a_brief_fault_resumes_at_once_with_the_integrators_held() -> None:
    wd = in_long_fault(t_fault=1.0)
    # Bad data: every safe tick holds the integrators.
    for k in range(1, 5):
        first, _ = tick(wd, 1.0 + 0.001 * k, stamps(0.9))
        assert (first.action, first.hold) == (Action.SAFE, True)
    # Good again within reset_after_s of the fault's start: the law steps, not reset.
    first, final = tick(wd, 1.0 + RESET_AFTER - 0.001)
    assert (first.action, first.reset, first.event) == (Action.STEP, False, Event.RESUMED)
    assert first.note == "data good again after a brief fault: law resumed, integrators held"
    assert final.action is Action.COMMAND
    assert wd.good_streak == 0
    assert counts(wd) == ("running", 1, 5, 0, 0)


def test_a_fault_of_exactly_reset_after_s_is_still_brief() -> None:
    # Binary-exact numbers: 0.75 - 0.5 == 0.25 == reset_after_s.
    wd = make(reset_after_s=0.25)
    tick(wd, 0.499)
    tick(wd, 0.5, stamps(0.4))
    first, _ = tick(wd, 0.75)
    assert first.event is Event.RESUMED
    wd = make(reset_after_s=0.25)
    tick(wd, 0.499)
    tick(wd, 0.5, stamps(0.4))
    first, _ = tick(wd, 0.75 + 2**-20)
    assert first.reason == f"recovering (1/{RECOVERY} good ticks)"


def test_a_brief_fault_whose_step_falls_back_stays_in_the_same_fault() -> None:
    wd = in_long_fault(t_fault=1.0)
    _, final = tick(wd, 1.05, law_ok=False)
    assert (final.action, final.hold, final.event) == (Action.SAFE, False, None)
    assert (wd.fault_since, counts(wd)) == (1.0, ("fault", 1, 2, 0, 0))


def test_a_long_fault_waits_recovery_ticks_good_ticks_then_resets_and_re_engages() -> None:
    wd = in_long_fault(t_fault=1.0)
    t = 1.0 + RESET_AFTER + 0.001
    for n in range(1, RECOVERY):
        first, _ = tick(wd, t)
        # The safe command, integrators held; the data is good (the command is stamped with it).
        assert first.action is Action.SAFE
        assert first.reason == f"recovering ({n}/{RECOVERY} good ticks)"
        assert (first.hold, first.data_good, first.event) == (True, True, None)
        assert (wd.state, wd.good_streak) == (State.FAULT, n)
        t += 0.001
    first, final = tick(wd, t)
    assert (first.action, first.reset, first.event) == (Action.STEP, True, Event.RESET)
    assert first.note == f"data good for {RECOVERY} ticks: law reset and re-engaged"
    assert final.action is Action.COMMAND
    assert (wd.state, wd.reason, wd.good_streak) == (State.RUNNING, "", 0)
    # One fault; its first tick plus recovery_ticks - 1 recovering ticks on the safe command.
    assert counts(wd) == ("running", 1, RECOVERY, 0, 0)


@pytest.mark.parametrize("ticks", [0, 1])
def test_with_recovery_ticks_0_or_1_the_first_good_tick_after_a_long_fault_resets(ticks: int) -> None:
    wd = in_long_fault(t_fault=1.0)
    wd.reconfigure(dataclasses.replace(wd.config, recovery_ticks=ticks))
    first, final = tick(wd, 1.5)
    assert (first.action, first.reset, final.action) == (Action.STEP, True, Action.COMMAND)


def test_a_fault_during_recovery_restarts_the_count_and_is_the_same_fault() -> None:
    wd = in_long_fault(t_fault=1.0)
    tick(wd, 1.5)
    tick(wd, 1.501)
    assert wd.good_streak == 2
    first, _ = tick(wd, 1.502, stamps(1.4))
    assert first.action is Action.SAFE
    assert first.reason.startswith("joint_states stale: ")
    assert (first.hold, first.event) == (True, None)
    assert (wd.good_streak, wd.fault_since) == (0, 1.0)
    first, _ = tick(wd, 1.503)
    assert first.reason == f"recovering (1/{RECOVERY} good ticks)"
    assert counts(wd) == ("fault", 1, 5, 0, 0)


def test_a_law_that_falls_back_right_after_the_reset_recovers_again_from_the_start() -> None:
    wd = in_long_fault(t_fault=1.0)
    for k in range(RECOVERY - 1):
        tick(wd, 1.5 + 0.001 * k)
    first, final = tick(wd, 1.6, law_ok=False, law_reason="saturated")
    assert first.reset
    assert (final.action, final.hold, final.event) == (Action.SAFE, False, None)
    assert final.reason == "law fell back: saturated"
    assert (wd.state, wd.good_streak, wd.fault_since) == (State.FAULT, 0, 1.0)
    first, _ = tick(wd, 1.601)
    assert first.reason == f"recovering (1/{RECOVERY} good ticks)"


def test_a_second_fault_after_recovery_counts_again_from_its_own_start() -> None:
    wd = in_long_fault(t_fault=1.0)
    tick(wd, 1.05)
    assert wd.state is State.RUNNING
    first, _ = tick(wd, 2.0, stamps(1.9))
    assert first.event is Event.FAULT
    assert (wd.fault_since, wd.faults_total) == (2.0, 2)
    # Brief, measured from the second fault's start, not the first.
    first, _ = tick(wd, 2.1)
    assert first.event is Event.RESUMED


# --- counters and configuration ----------------------------------------------------------------------


def test_the_counters_over_a_mixed_run() -> None:
    wd = make(recheck=True)
    tick(wd, 0.999, stamps(0.999, reference=None))  # init: a safe tick, no fault
    tick(wd, 1.0)  # running
    tick(wd, 1.011, stamps(1.0))  # deferred
    tick(wd, 1.012)  # cleared
    tick(wd, 1.023, stamps(1.012))  # deferred
    tick(wd, 1.024, stamps(1.012))  # confirmed: fault 1
    tick(wd, 1.025)  # brief: resumed
    tick(wd, 1.026, invalid={"spool": "nan"})  # fault 2, not deferred
    tick(wd, 1.5)  # recovering 1/3
    tick(wd, 1.501)  # recovering 2/3
    tick(wd, 1.502)  # reset, running
    tick(wd, 1.503, law_ok=False)  # fault 3
    assert counts(wd) == ("fault", 3, 6, 2, 1)


def test_reconfigure_applies_from_the_next_tick_and_keeps_the_state() -> None:
    wd = in_long_fault(t_fault=1.0)
    tick(wd, 1.5)
    wd.reconfigure(
        dataclasses.replace(wd.config, recovery_ticks=5, stale_timeout_s=0.5, reference_timeout_s=0.5)
    )
    first, _ = tick(wd, 1.501, stamps(1.2))
    assert first.reason == "recovering (2/5 good ticks)"
    assert wd.config.stale_timeout_s == 0.5
    wd.reconfigure(dataclasses.replace(wd.config, reset_after_s=1.0))
    first, _ = tick(wd, 1.502)
    assert first.event is Event.RESUMED
    assert wd.faults_total == 1


@pytest.mark.parametrize(
    "changes",
    [
        {"stale_timeout_s": 0.0},
        {"recovery_ticks": -1},
        {"reset_after_s": -0.1},
        {"recovery_ticks": 2.5},
        {"own_stall_after_s": -0.001},
    ],
)
def test_an_invalid_config_is_refused_naming_the_field(changes: dict[str, object]) -> None:
    (name,) = changes
    with pytest.raises(ParameterError, match=name):
        WatchdogConfig(**changes)  # type: ignore[arg-type]


def test_state_reads_as_the_string_diagnostics_reports() -> None:
    assert [str(s) for s in State] == ["init", "running", "fault"]
    # Equal to its string, as callers that compare with "running" expect.
    expected: object = "running"
    assert expected == State.RUNNING


def test_the_watchdog_imports_no_rclpy() -> None:
    """A pure core: importable (and testable, and usable offline) without ROS."""
    code = "import sys, eh_controller.core.watchdog; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_a_late_reference_is_extrapolated_until_its_own_timeout_not_the_sensors() -> None:
    """The reference is not a safety input (issue 12): older than stale_timeout_s but within
    reference_timeout_s the law runs on (the node moves it along its derivatives); beyond, a fault."""
    wd = make(reference_timeout_s=0.05)
    tick(wd, 0.0)
    late, _ = tick(wd, 1.0, stamps(1.0, reference=1.0 - 0.03))
    assert late.action is Action.STEP
    assert wd.check(1.0, stamps(1.0, reference=1.0 - 0.06), NO_REJECTIONS).startswith("reference stale")
    gone, _ = tick(wd, 1.1, stamps(1.1, reference=1.1 - 0.06))
    assert gone.action is Action.SAFE
    # The sensors keep their own, shorter timeout.
    assert wd.check(2.0, stamps(2.0, spool=2.0 - 0.02), NO_REJECTIONS).startswith("spool stale")


# --- the controller's own stalls (own_stall_after_s) ------------------------------------------------

OWN = 0.002


def ticking(wd: Watchdog, t0: float, t1: float, sample: float, step: float = 0.001) -> list[Decision]:
    """Ticks every ``step`` from ``t0`` to ``t1`` (inclusive) with every input last stamped ``sample``."""
    decisions = []
    for k in range(round((t1 - t0) / step) + 1):
        decisions.append(tick(wd, t0 + k * step, stamps(sample))[1])
    return decisions


def test_a_stall_of_the_controller_itself_does_not_age_the_samples() -> None:
    wd = running(t=1.0, own_stall_after_s=OWN)
    ticking(wd, 1.001, 1.005, 1.005)  # ticks on time, the last sample at 1.005
    # The controller is held up for 25 ms (no tick): 25 - 2 ms do not count, the age is 2 ms.
    _, final = tick(wd, 1.030, stamps(1.005))
    assert final.action is Action.COMMAND
    assert counts(wd) == ("running", 0, 0, 0, 0)
    assert wd.own_stall_total_s == pytest.approx(0.023)
    # Without the rule the same tick is the fault.
    off = running(t=1.0)
    ticking(off, 1.001, 1.005, 1.005)
    _, final = tick(off, 1.030, stamps(1.005))
    assert final.action is Action.SAFE
    assert off.faults_total == 1
    assert off.own_stall_total_s == 0.0


def test_sensors_silent_while_the_controller_ticks_on_time_are_stale_after_the_timeout() -> None:
    wd = running(t=1.0, own_stall_after_s=OWN)
    decisions = ticking(wd, 1.001, 1.020, 1.0)
    actions = [d.action for d in decisions]
    # Fresh for stale_timeout_s (10 ticks), then the fault exactly as without the rule.
    assert actions[:10] == [Action.COMMAND] * 10
    assert actions[10:] == [Action.SAFE] * 10
    assert wd.faults_total == 1
    assert wd.own_stall_total_s == 0.0


def test_after_a_stall_the_samples_age_again_from_the_resumption() -> None:
    wd = running(t=1.0, own_stall_after_s=OWN)
    ticking(wd, 1.001, 1.004, 1.004)
    tick(wd, 1.0505, stamps(1.004))  # a 46.5 ms stall: 44.5 ms not counted, the sample 2 ms old
    # No new sample after the stall: stale once the ticks on time add 8 ms more (age t - 1.0485).
    decisions = ticking(wd, 1.051, 1.060, 1.004)
    actions = [d.action for d in decisions]
    assert actions[:8] == [Action.COMMAND] * 8
    assert actions[8:] == [Action.SAFE] * 2
    assert wd.fault_since == pytest.approx(1.059)


def test_a_sample_that_arrived_after_a_stall_gets_no_credit_for_it() -> None:
    wd = running(t=1.0, own_stall_after_s=OWN)
    tick(wd, 1.030)  # a stall from 1.0 to 1.03, then a sample stamped 1.03
    ticking(wd, 1.031, 1.040, 1.030)  # 10 ms on time since that sample: still good
    _, final = tick(wd, 1.041, stamps(1.030))
    assert final.action is Action.SAFE  # 11 ms old: the earlier stall does not count for it
    assert "stale: 11.0 ms" in final.reason


def test_a_tick_late_by_less_than_the_allowance_counts_in_full() -> None:
    wd = running(t=1.0, own_stall_after_s=OWN)
    for t in (1.0019, 1.0038, 1.0057, 1.0076, 1.0095):  # every gap just within the allowance
        tick(wd, t, stamps(1.0))
    _, final = tick(wd, 1.0105, stamps(1.0))
    assert final.action is Action.SAFE
    assert wd.own_stall_total_s == 0.0
