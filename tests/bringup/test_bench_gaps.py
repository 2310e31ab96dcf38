"""The sensor-gap study (eh_bringup.bench.gaps): the policies do what the docstring says, offline."""

from __future__ import annotations

import pytest

from eh_bringup.bench.gaps import Policy, main, run


def test_safe_at_once_faults_every_gap_and_holding_rides_through_short_ones() -> None:
    # 4 s with a gap every 0.5 s from 2 s: gaps at 2.0, 2.5, 3.0, 3.5 s.
    safe = run(Policy("safe"), 0.005, 4.0, 0.5)
    hold = run(Policy("hold", 0.010), 0.005, 4.0, 0.5)
    step = run(Policy("step", 0.010), 0.005, 4.0, 0.5)
    assert safe.faults == 4
    assert hold.faults == 0
    assert step.faults == 0
    assert hold.unobserved_travel == 0.0, "a gap shorter than the hold never reaches the safe command"
    # Centring the valve for 5 ms while the reference moves costs tracking; holding does not.
    assert safe.after_gap > 2 * hold.after_gap
    assert hold.peak < 1e-3


def test_a_gap_longer_than_the_hold_goes_safe_after_travelling_unobserved() -> None:
    hold = run(Policy("hold", 0.005), 0.020, 4.0, 0.5)
    assert hold.faults == 4
    # The piston moved while unobserved, less than at full speed for the hold (1.3 m/s * 5 ms).
    assert 0.0 < hold.unobserved_travel < 1.4 * 0.005


def test_main_refuses_a_bad_list(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--gaps", "two"])
    assert exit_info.value.code == 2
    assert "--gaps and --holds take numbers in ms" in capsys.readouterr().err
