"""The compiled closed loop with command delay (bench.robustness, bench.delay) and the realtime preset.

A real-time loop delivers each command some whole periods after its sample;
the compiled loop models that with a per-period delay schedule, the plant
applying the newest command that has arrived. These tests hold it to a
plain Python loop of the same rule, and the ``realtime`` preset to its
reason to exist (deterministic simulations, no timing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eh_bringup.bench.delay import BUSY, QUIET, DelayProfile, delayed_errors
from eh_bringup.bringup import RunOptions, build_params
from eh_bringup.closed_loop import controller_arrays, reference_table, rms_after, simulate
from eh_controller.core.registry import PRESETS, make_controller
from eh_msgs_py.samples import Measurement
from eh_plant_sim.core import SimulationConfig, SimulationPlant
from eh_reference.core import ReferenceConfig, make_reference

PERIOD = 1e-3


def _python_loop(kind: str, delays: np.ndarray) -> np.ndarray:
    """x1 - r per period with the newest arrived command held (the rule, written out plainly)."""
    plant = SimulationPlant(SimulationConfig())
    reference = make_reference(ReferenceConfig(), start_position=float(plant.state[0]))
    controller = make_controller(kind)
    commands: list[float] = []
    errors = []
    applied = -1
    for k in range(delays.size):
        t = k * PERIOD
        x = plant.state
        sample = reference.sample(t)
        commands.append(controller.step(Measurement(t, x[0], x[1], x[2], x[3]), sample).u)
        errors.append(float(x[0]) - sample.r)
        arrived = [j for j in range(applied + 1, k + 1) if j + delays[j] <= k]
        if arrived:
            applied = max(arrived)
        plant.step(commands[applied] if applied >= 0 else 0.0)
    return np.asarray(errors)


@pytest.mark.parametrize("kind", ["bcsm-hinf", "pid"])
def test_compiled_delay_schedule_matches_the_plain_loop(kind: str) -> None:
    config = SimulationConfig()
    references = reference_table(config, 1.5)
    delays = DelayProfile("mixed", (0.4, 0.3, 0.2, 0.1)).schedule(references.shape[0], seed=3)
    assert {0, 1, 2, 3} <= set(delays.tolist())
    errors, _, done = simulate(*controller_arrays(kind), config, references, delays)
    assert done == references.shape[0]
    np.testing.assert_allclose(errors, _python_loop(kind, delays), rtol=0, atol=1e-12)


def test_constant_delay_matches_the_python_delay_bench() -> None:
    config = SimulationConfig()
    references = reference_table(config, 3.0)
    arrays = controller_arrays("bcsm-hinf")
    for delay in (0, 2):
        errors, _, done = simulate(*arrays, config, references, np.full(references.shape[0], delay))
        assert rms_after(errors, done, PERIOD) == pytest.approx(delayed_errors("bcsm-hinf", delay, 3.0)[0])
    errors_none, _, _ = simulate(*arrays, config, references)
    errors_late, _, _ = simulate(*arrays, config, references, np.full(references.shape[0], 2))
    assert not np.allclose(errors_none, errors_late)


def test_bad_delay_schedules_are_refused() -> None:
    config = SimulationConfig()
    references = reference_table(config, 0.01)
    arrays = controller_arrays("pid")
    with pytest.raises(ValueError, match="non-negative"):
        simulate(*arrays, config, references, np.full(references.shape[0], -1))
    with pytest.raises(ValueError, match="non-negative"):
        simulate(*arrays, config, references, np.zeros(3, dtype=np.int64))


def test_delay_profiles_draw_their_histogram_reproducibly() -> None:
    for profile in (QUIET, BUSY):
        drawn = profile.schedule(40_000, seed=5)
        share = np.bincount(drawn, minlength=len(profile.probabilities)) / drawn.size
        np.testing.assert_allclose(share, profile.probabilities, atol=0.01)
        assert np.array_equal(drawn, profile.schedule(40_000, seed=5))
        assert not np.array_equal(drawn, profile.schedule(40_000, seed=6))


def test_realtime_preset_trades_delay_free_accuracy_for_delay_tolerance() -> None:
    assert "realtime" in PRESETS["bcsm-hinf"]
    config = SimulationConfig()
    references = reference_table(config, 8.0)
    jitter = BUSY.schedule(references.shape[0])
    rms = {}
    for preset in ("tuned", "realtime"):
        arrays = controller_arrays("bcsm-hinf", preset)
        errors_none, _, done_none = simulate(*arrays, config, references)
        errors_busy, _, done_busy = simulate(*arrays, config, references, jitter)
        rms[preset] = (rms_after(errors_none, done_none, PERIOD), rms_after(errors_busy, done_busy, PERIOD))
    assert rms["tuned"][0] < rms["realtime"][0], rms
    assert rms["realtime"][1] < 0.5 * rms["tuned"][1], rms


def test_realtime_bringup_picks_the_law_for_where_the_plant_is_unless_another_is_named(
    tmp_path: Path,
) -> None:
    controller = "controller_node"

    def preset(**options: object) -> tuple[str, str]:
        values = build_params(RunOptions(**options), tmp_path, None)[controller]  # type: ignore[arg-type]
        return values["controller_kind"], values["controller_preset"]

    # Real time: 'driver' wherever the plant is (in the container's cycle the command lands 0.2-0.3 ms
    # into its period, where 'tuned' chatters); lockstep: the kind's default ('tuned').
    assert preset(mode="realtime") == ("bcsm-hinf", "driver")
    assert preset(mode="realtime", layout="driver") == ("bcsm-hinf", "driver")
    assert preset(mode="realtime", layout="processes") == ("bcsm-hinf", "driver")
    assert preset(mode="realtime", simulator=False) == ("bcsm-hinf", "driver")
    assert preset(mode="lockstep")[1] == ""
    assert preset(mode="realtime", controller="pid") == ("pid", "")
    assert preset(mode="realtime", layout="driver", controller="pid") == ("pid", "")
    assert preset(mode="realtime", controller="bcsm-hinf", preset="paper") == ("bcsm-hinf", "paper")
    assert preset(mode="realtime", layout="driver", preset="realtime") == ("bcsm-hinf", "realtime")
    assert preset(mode="realtime", controller="bcsm-hinf") == ("bcsm-hinf", "driver")
