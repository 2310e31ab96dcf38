"""Plant model: friction eq. (46), the load switch, the servovalves, physical limits, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eh_plant_sim.core import (
    DesignModelPlant,
    DisturbanceParameters,
    PlantParameters,
    SimulationConfig,
    SimulationPlant,
    disturbance_force,
    external_load,
    friction_force,
)

PAPER = DisturbanceParameters()
QUIET = SimulationConfig(disturbance=DisturbanceParameters(load_enabled=False, friction_enabled=False))


def stribeck(speed: float) -> float:
    """The slip branch as written in NOTES.md: 125 exp(-(|x2| - 0.01) / 0.013) + 100 [N]."""
    return 125.0 * math.exp(-(speed - 0.01) / 0.013) + 100.0


@pytest.mark.parametrize("velocity", [0.0101, 0.02, 0.05, 0.3])
def test_friction_slip_branches_follow_eq_46_and_are_odd(velocity: float) -> None:
    assert friction_force(velocity, 1.0, PAPER) == pytest.approx(stribeck(velocity), rel=1e-12)
    assert friction_force(-velocity, -1.0, PAPER) == pytest.approx(-stribeck(velocity), rel=1e-12)


def test_friction_slip_branch_ignores_the_increment_sign() -> None:
    assert friction_force(0.05, -1.0, PAPER) == friction_force(0.05, 1.0, PAPER)


def test_friction_decays_to_coulomb_level_at_high_speed() -> None:
    assert friction_force(1.0, 0.0, PAPER) == pytest.approx(100.0, abs=1e-9)
    assert friction_force(-1.0, 0.0, PAPER) == pytest.approx(-100.0, abs=1e-9)


@pytest.mark.parametrize("velocity", [-0.01, -0.005, 0.0, 0.004, 0.01])
def test_friction_stick_band_uses_the_increment_sign(velocity: float) -> None:
    assert friction_force(velocity, 1.0, PAPER) == 225.0
    assert friction_force(velocity, -1.0, PAPER) == -225.0
    assert friction_force(velocity, 0.0, PAPER) == 0.0


def test_friction_is_continuous_at_the_band_edges_when_moving_outward() -> None:
    eps = 1e-9
    assert friction_force(0.01 + eps, 1.0, PAPER) == pytest.approx(friction_force(0.01, 1.0, PAPER), abs=1e-4)
    assert friction_force(-0.01 - eps, -1.0, PAPER) == pytest.approx(
        friction_force(-0.01, -1.0, PAPER), abs=1e-4
    )
    # entering the band while slowing down flips the stick force (Karnopp): a 450 N step
    assert friction_force(0.01 + eps, -1.0, PAPER) - friction_force(0.01, -1.0, PAPER) == pytest.approx(
        450.0, abs=1e-4
    )


def test_friction_scale_and_switch() -> None:
    doubled = DisturbanceParameters(friction_scale=2.0)
    assert friction_force(0.02, 1.0, doubled) == pytest.approx(2.0 * stribeck(0.02))
    assert friction_force(0.005, -1.0, doubled) == -450.0
    off = DisturbanceParameters(friction_enabled=False)
    assert friction_force(0.02, 1.0, off) == 0.0
    assert friction_force(0.0, 1.0, off) == 0.0


def test_load_follows_the_paper_and_scales_only_its_amplitude() -> None:
    for t in (0.0, 0.1, 0.37, 2.0):
        assert external_load(t, PAPER) == pytest.approx(1500.0 + 240.0 * math.sin(12.0 * t), rel=1e-12)
        half = DisturbanceParameters(load_scale=0.5)
        assert external_load(t, half) == pytest.approx(1500.0 + 120.0 * math.sin(12.0 * t), rel=1e-12)


def test_switching_both_terms_off_gives_w_zero() -> None:
    off = DisturbanceParameters(load_enabled=False, friction_enabled=False)
    for t, velocity, sign in [(0.0, 0.0, 1.0), (0.3, 0.005, -1.0), (1.7, 0.2, 1.0), (5.0, -0.4, 0.0)]:
        assert disturbance_force(t, velocity, sign, off) == 0.0
    assert disturbance_force(0.3, 0.02, 1.0, PAPER) == pytest.approx(
        1500.0 + 240.0 * math.sin(3.6) + stribeck(0.02)
    )


def test_quiet_plant_at_rest_stays_at_rest_and_the_load_pushes_it_back() -> None:
    quiet = SimulationPlant(QUIET)
    for _ in range(100):
        quiet.step(0.0)
    assert np.array_equal(quiet.state, np.zeros(5))
    loaded = SimulationPlant(SimulationConfig(disturbance=DisturbanceParameters(friction_enabled=False)))
    for _ in range(100):
        loaded.step(0.0)
    assert loaded.state[0] < 0.0  # w > 0 acts against positive x1


def test_friction_at_rest_starts_from_a_zero_increment() -> None:
    plant = SimulationPlant(SimulationConfig(disturbance=DisturbanceParameters(load_enabled=False)))
    for _ in range(10):
        plant.step(0.0)
    assert np.array_equal(plant.state, np.zeros(5))


def test_servovalves_settle_at_their_dc_gain() -> None:
    u = 1e-3
    second = SimulationPlant(QUIET)
    first = DesignModelPlant(QUIET)
    for _ in range(100):
        x5 = second.step(u)
        x4 = first.step(u)
    assert x5.shape == (5,)
    assert x4.shape == (4,)
    params = PlantParameters()
    assert x5[3] == pytest.approx(params.valve_cn / params.valve_an * u, rel=1e-6)
    assert x4[3] == pytest.approx(params.valve_gain * u, rel=1e-9)


def test_design_model_derivative_is_eq_8() -> None:
    plant = DesignModelPlant(QUIET)
    p = PlantParameters()
    state = np.array([0.01, 0.05, 2.0e6, 1e-4])
    derivative = plant.state_derivative(state, 2e-4, 0.0)
    expected = [
        0.05,
        (-p.spring_stiffness * 0.01 - p.viscous_damping * 0.05 + p.piston_area * 2.0e6) / p.mass,
        -p.alpha * 0.05 - p.beta * 2.0e6 + p.gamma * math.sqrt(p.supply_pressure - 2.0e6) * 1e-4,
        (p.valve_gain * 2e-4 - 1e-4) / p.valve_time_constant,
    ]
    assert derivative == pytest.approx(expected, rel=1e-12)


def test_time_and_reset() -> None:
    plant = SimulationPlant(SimulationConfig())
    for _ in range(7):
        plant.step(1e-4)
    assert plant.time == pytest.approx(7e-3)
    plant.reset([0.01, 0.0, 1e6, 0.0, 0.0], time=3.0)
    assert plant.time == 3.0
    assert plant.state.tolist() == [0.01, 0.0, 1e6, 0.0, 0.0]
    plant.state[0] = 5.0  # a copy: the plant is unaffected
    assert plant.state[0] == 0.01
    with pytest.raises(ValueError, match="expected 5 values"):
        plant.reset([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="exceeds the supply pressure"):
        plant.reset([0.0, 0.0, 2e7, 0.0, 0.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_raises_and_leaves_the_state(bad: float) -> None:
    plant = SimulationPlant(SimulationConfig())
    plant.step(1e-4)
    before, at = plant.state, plant.time
    with pytest.raises(ValueError, match="must be finite"):
        plant.step(bad)
    assert np.array_equal(plant.state, before)
    assert plant.time == at


def test_orifice_clamp_keeps_the_state_finite_under_extreme_input() -> None:
    supply = PlantParameters().supply_pressure
    plant = SimulationPlant(SimulationConfig())
    # load pressure at the supply pressure and the valve driven hard open: Ps - sgn(x4) x3 would go negative
    plant.reset([0.0, 0.0, supply, 0.0, 0.0])
    for k in range(2000):
        state = plant.step(1.0 if (k // 50) % 2 == 0 else -1.0)
        assert np.all(np.isfinite(state))
        assert abs(state[2]) <= supply
