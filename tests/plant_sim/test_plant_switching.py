"""A command arriving during a period: the plant core switches on a sub-step, and the real-time
simulator node applies it from its arrival (``arrival``) or from the next boundary (``next_period``)."""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from eh_plant_sim.core import SimulationPlant, load_simulation_config

U_OLD, U_NEW = 0.004, -0.006


def _plant() -> SimulationPlant:
    plant = SimulationPlant(load_simulation_config())
    plant.reset([0.01, 0.05, 2e5, 1e-4, 0.0])
    return plant


def test_a_switch_at_either_end_is_one_held_input_bit_for_bit() -> None:
    for switch, held in ((0, U_NEW), (10, U_OLD), (99, U_OLD), (-3, U_NEW)):
        a, b = _plant(), _plant()
        a.step_switching(U_OLD, U_NEW, switch)
        b.step(held)
        np.testing.assert_array_equal(a.state, b.state)


def test_a_switch_mid_period_lies_between_the_two_held_inputs_and_moves_with_the_switch() -> None:
    spools = []
    for switch in range(11):
        plant = _plant()
        plant.step_switching(U_OLD, U_NEW, switch)
        spools.append(plant.state[3])
    # The later the new (more negative) command acts, the less the spool moves towards it.
    assert all(later > earlier for earlier, later in itertools.pairwise(spools))
    assert spools[0] < spools[5] < spools[10]


def test_non_finite_inputs_leave_the_state_unchanged() -> None:
    plant = _plant()
    before = plant.state
    with pytest.raises(ValueError, match="finite"):
        plant.step_switching(U_OLD, float("nan"), 5)
    np.testing.assert_array_equal(plant.state, before)
    assert plant.time == 0.0


@pytest.fixture
def sim(ros_domain: int, request: pytest.FixtureRequest) -> Iterator[Any]:
    import rclpy
    import rclpy.utilities

    from eh_plant_sim.node import PlantSimNode

    timing = request.param
    rclpy.init(
        args=["--ros-args", "-p", "mode:=realtime", "-p", f"command_timing:={timing}"], domain_id=ros_domain
    )
    node = PlantSimNode()
    node.trigger_configure()  # the rig is built in configure
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()


def _queue(node: Any, offsets_ns: list[int], u: list[float]) -> None:
    start = node.now_ns()
    node.rig.arrivals = deque((start + off, value, start) for off, value in zip(offsets_ns, u, strict=True))


@pytest.mark.ros
@pytest.mark.parametrize("sim", ["arrival"], indirect=True)
def test_arrival_timing_applies_the_newest_command_from_its_sub_step(sim: Any) -> None:
    rig = sim.rig
    rig.u = U_OLD
    _queue(sim, [150_000, 420_000], [0.001, U_NEW])  # 0.15 ms and 0.42 ms into the period
    held, switch = rig.take_commands()
    assert (held, switch, rig.u) == (U_OLD, 5, U_NEW)  # 0.42 ms -> the sub-step boundary at 0.5 ms
    assert rig.superseded == 1
    _queue(sim, [1_000_000], [0.002])  # the next period's: not yet
    assert rig.take_commands() == (U_NEW, 0)
    assert len(rig.arrivals) == 1


@pytest.mark.ros
@pytest.mark.parametrize("sim", ["next_period"], indirect=True)
def test_next_period_timing_applies_commands_from_the_boundary_after_their_arrival(sim: Any) -> None:
    rig = sim.rig
    rig.u = U_OLD
    _queue(sim, [420_000], [U_NEW])  # arrived during this period: acts from the next boundary
    assert rig.take_commands() == (U_OLD, 0)
    assert rig.u == U_OLD
    rig.steps += 1  # the period was integrated; the next one starts at the command's next boundary
    assert rig.take_commands() == (U_NEW, 0)
    assert rig.u == U_NEW
    assert sim.driver_cycle
