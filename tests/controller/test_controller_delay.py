"""The law designed for a known command delay (eh_controller.core.delay, preset 'driver').

A driver in its own process applies each command at the next period
boundary: one period late. These tests hold the compensated law to its
reason to exist in the compiled offline loop (one period late, and 0-2
periods at random), to the plain law when no delay is configured, and its
predictor to analytic solutions of the design model and the servovalve.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from eh_bringup.bench.delay import ONE_JITTER
from eh_bringup.closed_loop import controller_arrays, reference_table, rms_after, simulate
from eh_controller.core import _kernels, delay
from eh_controller.core.bcsm import BcsmController, delay_compensated
from eh_controller.core.config import MAX_DELAY_PERIODS, BcsmConfig, DelayCompensation
from eh_controller.core.registry import PRESETS, load_controller_config, make_controller
from eh_msgs_py.params import ParameterError
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import DesignModelPlant, SimulationConfig, SimulationPlant
from eh_reference.core import ReferenceConfig, ReferenceGenerator, make_reference

PERIOD = 1e-3
ONE_PERIOD = "1 period"


def _rms(kind_preset: tuple[str, dict[str, float]], delays: np.ndarray, references: np.ndarray) -> float:
    preset, overrides = kind_preset
    errors, _, done = simulate(
        *controller_arrays("bcsm-hinf", preset, overrides), SimulationConfig(), references, delays
    )
    return rms_after(errors, done, PERIOD)


@pytest.fixture(scope="module")
def references() -> np.ndarray:
    return reference_table(SimulationConfig(), 8.0)


def test_prediction_beats_the_plain_law_under_a_one_period_delay(references: np.ndarray) -> None:
    late = np.ones(references.shape[0], dtype=np.int64)
    jitter = ONE_JITTER.schedule(references.shape[0])
    plain: tuple[str, dict[str, float]] = ("tuned", {})
    predicted = ("tuned", {"delay.periods": 1, "delay.velocity_observer_bandwidth": 1000.0})
    rms = {
        name: (_rms(law, late, references), _rms(law, jitter, references))
        for name, law in (("plain", plain), ("predicted", predicted), ("driver", ("driver", {})))
    }
    # 20 s runs (bench.delay): tuned 0.174 / 1.079 mm, the same gains predicted 0.035 / 0.039 mm,
    # the driver preset 0.061 / 0.065 mm. A predictor with the first-order valve gave 0.87 mm.
    assert rms["predicted"][0] < 0.3 * rms["plain"][0], rms
    assert rms["predicted"][1] < 0.1 * rms["plain"][1], rms
    assert rms["driver"][0] < 0.5 * rms["plain"][0], rms
    assert max(rms["driver"]) < 1e-4, rms


def test_the_delay_law_with_no_delay_is_the_plain_law() -> None:
    config = load_controller_config("bcsm-hinf", "tuned")
    assert isinstance(config, BcsmConfig)
    assert config.delay.periods == 0
    plain = BcsmController(config, PERIOD)
    c, s, step, hold = delay_compensated(config, plain.constants, PERIOD)
    s[_kernels.S_SPOOL] = s[_kernels.S_LAST_X3] = math.nan
    plain_state = np.zeros(_kernels.S_SIZE)
    plain_state[_kernels.S_SPOOL] = plain_state[_kernels.S_LAST_X3] = math.nan
    plant = SimulationPlant(SimulationConfig())
    reference = make_chen()
    for k in range(1500):
        x = plant.state
        sample = reference.sample(k * PERIOD)
        args = (x[0], math.nan if k >= 1000 else x[1], x[2], x[3], *_row(sample))
        if 500 <= k < 505:  # a sensor gap: both hold
            _kernels.bcsm_hold(plain.constants, plain_state)
            hold(c, s)
            plant.step(0.0)
            continue
        u_plain, status_plain = _kernels.bcsm_step(plain.constants, plain_state, *args)
        u, status = step(c, s, *args)
        assert (u, status) == (u_plain, status_plain), k
        np.testing.assert_array_equal(s[: _kernels.S_SIZE], plain_state)
        plant.step(u)


def make_chen() -> ReferenceGenerator:
    return make_reference(ReferenceConfig(), start_position=0.0)


def _row(sample: ReferenceSample) -> tuple[float, float, float, float, float]:
    return sample.r, sample.r_d1, sample.r_d2, sample.r_d3, sample.r_d4


def _driver_constants() -> np.ndarray:
    controller = make_controller("bcsm-hinf", "driver")
    assert isinstance(controller, BcsmController)
    return controller.constants


def test_prediction_of_the_hydraulics_matches_the_linear_solution() -> None:
    # Spool centred and held (x4 = x5 = 0, u = 0): no flow, and (8) is linear in x1, x2, x3 with the
    # estimated errors delta2, delta3 as constant inputs; its exact solution is a matrix exponential.
    c = _driver_constants()
    model = load_controller_config("bcsm-hinf", "driver").model  # type: ignore[union-attr]
    delta2, delta3 = 3.0, -2.0e8
    start = np.array([2e-3, 0.1, 1.5e6])
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[1, :] = (-model.a21, -model.a22, model.b2, delta2)
    a[2, :] = (0.0, -model.alpha, -model.beta, delta3)
    exact = (scipy.linalg.expm(a * PERIOD) @ np.append(start, 1.0))[:3]
    x = np.array([*start, 0.0, 0.0])
    delay.predict_period(c, x, 0.0, delta2, delta3)
    # RK4 at 0.25 ms against the 450 rad/s hydraulic mode: a few Pa; leaving out beta x3 costs about 1 kPa.
    assert np.all(np.abs(x[:3] - exact) < (1e-9, 1e-6, 5.0)), x[:3] - exact
    assert x[3] == 0.0
    assert x[4] == 0.0


def test_prediction_of_the_spool_matches_the_second_order_step_response() -> None:
    c = _driver_constants()
    settings = DelayCompensation()
    omega = math.sqrt(settings.valve_an)
    zeta = settings.valve_bn / (2.0 * omega)
    damped = omega * math.sqrt(1.0 - zeta**2)
    u = 0.01
    final = settings.valve_cn / settings.valve_an * u
    t = PERIOD
    envelope = math.exp(-zeta * omega * t)
    x4 = final * (1.0 - envelope * (math.cos(damped * t) + zeta * omega / damped * math.sin(damped * t)))
    x5 = final * envelope * (omega**2 / damped) * math.sin(damped * t)
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    delay.predict_period(c, x, u, 0.0, 0.0)
    # RK4 at 0.25 ms against the 507 rad/s valve: 2e-6 relative; without the damping bn it is 20 %.
    assert x[3] == pytest.approx(x4, rel=1e-5)
    assert x[4] == pytest.approx(x5, rel=1e-5)


def test_first_order_valve_option_predicts_the_design_models_spool() -> None:
    config = load_controller_config("bcsm-hinf", "driver", {"delay.valve": "first-order"})
    assert isinstance(config, BcsmConfig)
    controller = BcsmController(config, PERIOD)
    c = controller.constants
    model = config.model
    u = 0.01
    x = np.array([0.0, 0.0, 0.0, 2e-4, 0.0])
    delay.predict_period(c, x, u, 0.0, 0.0)
    decay = math.exp(-PERIOD / model.tau)
    assert x[3] == pytest.approx(decay * 2e-4 + (1.0 - decay) * model.Ka * u, rel=1e-5)
    s = np.zeros(delay.E_SIZE)
    s[delay.E_LAST_X4] = 1e-3
    assert delay.spool_velocity(c, s, 2e-3) == 0.0  # (7) has no spool velocity


@pytest.mark.parametrize(
    ("plant_type", "right", "wrong"),
    [
        (SimulationPlant, "second-order", "first-order"),
        (DesignModelPlant, "first-order", "second-order"),
    ],
)
def test_the_predictions_valve_must_be_the_plants(plant_type: type, right: str, wrong: str) -> None:
    # 20 s, one period late: on the simulation plant (valve (6)) 0.061 mm against 0.201 mm with (7);
    # on the design model (valve (7)) 0.056 mm against 0.151 mm with (6).
    rms = {}
    for valve in (right, wrong):
        controller = make_controller("bcsm-hinf", "driver", {"delay.valve": valve})
        plant = plant_type(SimulationConfig())
        reference = make_chen()
        pending = 0.0
        errors = []
        for k in range(6000):
            x = plant.state
            sample = reference.sample(k * PERIOD)
            out = controller.step(Measurement(k * PERIOD, x[0], x[1], x[2], x[3]), sample)
            plant.step(pending)
            pending = out.u
            errors.append(x[0] - sample.r)
        rms[valve] = float(np.sqrt(np.mean(np.square(errors[2000:]))))
    assert rms[right] < 0.6 * rms[wrong], rms
    assert rms[right] < 1e-4, rms


def test_spool_velocity_is_rebuilt_from_two_spool_samples() -> None:
    c = _driver_constants()
    phi = c[delay.D_PHI : delay.D_PHI + 4].reshape(2, 2)
    gamma = c[delay.D_PHI + 4 : delay.D_PHI + 6]
    valve = np.array([1.2e-3, -0.35])  # x4 [m], x5 [m/s]: the true valve state
    s = np.zeros(delay.E_SIZE)
    s[delay.E_LAST_X4] = valve[0]
    s[delay.E_SPOOL_VELOCITY] = 0.2  # a wrong estimate of x5
    s[delay.E_LAST_APPLIED] = u = -0.004
    valve = phi @ valve + gamma * u
    assert delay.spool_velocity(c, s, valve[0]) == pytest.approx(valve[1], rel=1e-9)
    s[delay.E_LAST_X4] = math.nan  # after a reset or a gap: no estimate, x5 taken as 0
    assert delay.spool_velocity(c, s, valve[0]) == 0.0


def test_reference_shift_is_the_reference_samples_own() -> None:
    sample = ReferenceSample(1.0, 0.01, -0.2, 3.0, 40.0, -500.0)
    for h in (0.0, 1e-3, 2e-3):
        shifted = sample.at(1.0 + h)
        assert delay.shifted_reference(h, *_row(sample)) == pytest.approx(_row(shifted), rel=1e-15)


def test_pending_commands_reach_the_observer_in_order() -> None:
    controller = make_controller("bcsm-hinf", "driver")
    assert isinstance(controller, BcsmController)
    state = controller._s  # the law's own state, read to check the queue
    sample = ReferenceSample(0.0, 1e-3, 0.0, 0.0, 0.0, 0.0)
    first = controller.step(Measurement(0.0, 0.0, 0.0, 0.0, 0.0), sample)
    assert state[delay.E_PENDING] == first.u != 0.0
    # The observer was driven by the command that reached the valve meanwhile (the queue's 0), not u.
    assert state[_kernels.S_SPOOL] == pytest.approx(0.0, abs=1e-15)
    controller.step(Measurement(1e-3, 0.0, 0.0, 0.0, 0.0), sample.at(1e-3))
    c = controller.constants
    assert state[delay.E_LAST_APPLIED] == first.u
    assert state[_kernels.S_SPOOL] == pytest.approx(c[_kernels.C_GAIN_U] * first.u)
    controller.hold()  # a gap: the safe command joins the queue behind the last command
    assert state[delay.E_PENDING] == 0.0


def test_delay_settings_are_validated_and_the_driver_preset_has_one_period() -> None:
    assert "driver" in PRESETS["bcsm-hinf"]
    driver = load_controller_config("bcsm-hinf", "driver")
    assert isinstance(driver, BcsmConfig)
    assert driver.delay.periods == 1
    with pytest.raises(ParameterError, match="periods"):
        DelayCompensation(periods=MAX_DELAY_PERIODS + 1)
    with pytest.raises(ParameterError, match="periods"):
        load_controller_config("bcsm-hinf", "tuned", {"delay.periods": -1})
    with pytest.raises(ParameterError, match="valve"):
        load_controller_config("bcsm-hinf", "driver", {"delay.valve": "third-order"})
    two = dataclasses.replace(driver, delay=dataclasses.replace(driver.delay, periods=2))
    assert BcsmController(two, PERIOD).constants[delay.D_PERIODS] == 2.0
