"""The control law of Sec. III at 1 kHz: cancellation, derivatives, bound, anti-windup, tracking, bad data."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from eh_bag.metrics import tracking_metrics
from eh_bringup.closed_loop import run
from eh_controller.core import _kernels
from eh_controller.core.base import SAFE_COMMAND, Controller
from eh_controller.core.bcsm import BcsmController
from eh_controller.core.registry import CONTROLLER_KINDS, make_controller
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml
from eh_msgs_py.samples import Measurement, ReferenceSample
from eh_plant_sim.core import DesignModelPlant, DisturbanceParameters, SimulationConfig, SimulationPlant
from eh_reference.core import ReferenceConfig, ReferenceGenerator, make_reference

NO_DISTURBANCE = DisturbanceParameters(load_enabled=False, friction_enabled=False)


def chen_reference(start_position: float = 0.0) -> ReferenceGenerator:
    config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    return make_reference(config, start_position=start_position, start_time=0.0)


def test_design_model_error_decays_as_the_designed_poles_say() -> None:
    """w = 0, design model as plant: z obeys the linear system (33)-(35) of the synthesised gains."""
    # The linear error dynamics hold while the bound is inactive: a small initial error, a wide bound.
    # At 0.1 ms the sampled-data lag of the 1 kHz loop (half a period, measured by the benchmark) is
    # ten times smaller, so what remains is the cancellation itself.
    T = 1e-4
    controller = make_controller("bcsm-hinf", overrides={"u_max": 0.1}, sample_time=T)
    assert isinstance(controller, BcsmController)
    assert controller.block1 is not None
    assert controller.block3 is not None
    K01, k1, k2, K03, K3 = controller.gains
    model = controller.config.model
    x1_0 = 5e-4
    x3_0 = model.ks * x1_0 / model.La  # the spring held by the pressure: the piston starts at rest
    plant = DesignModelPlant(
        SimulationConfig(
            disturbance=NO_DISTURBANCE,
            control_period=T,
            substeps=1,
            initial_state=(x1_0, 0.0, x3_0, 0.0, 0.0),
        )
    )
    periods = 3000
    reach = 2  # z4 starts away from 0 (x4 = 0 but x4d != 0); the discrete law reaches it in a period
    z1 = np.empty(periods)
    x = plant.state
    xi = np.zeros(5)
    for k in range(periods):
        z1[k] = x[0]
        if k == reach:
            z01, z03 = controller.integral_states
            z3 = model.b2 * x[2] + K01 * z01 + k1 * x[0] + k2 * x[1]
            xi = np.array([z01, x[0], x[1], z03, z3])
        out = controller.step(
            Measurement(k * T, *map(float, x)), ReferenceSample(k * T, 0.0, 0.0, 0.0, 0.0, 0.0)
        )
        assert out.ok
        assert not out.saturated
        x = plant.step(out.u)
    # (34), (35) with z4 = 0: xi = (z01, z1, z2, z03, z3).
    closed = np.array(
        [
            [0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [-K01, -(model.a21 + k1), -(model.a22 + k2), 0.0, 1.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, -K03, -K3],
        ]
    )
    designed = sorted(abs(p) for p in (*controller.block1.poles, *controller.block3.poles))
    assert sorted(abs(p) for p in np.linalg.eigvals(closed)) == pytest.approx(designed, rel=1e-6)
    transition = scipy.linalg.expm(closed * T)
    predicted = np.empty(periods - reach)
    for k in range(periods - reach):
        predicted[k] = xi[1]
        xi = transition @ xi
    assert np.max(np.abs(z1[reach:] - predicted)) < 0.02 * x1_0
    assert abs(z1[-1]) < 0.01 * x1_0


def test_desired_spool_derivative_matches_finite_differences() -> None:
    """x4d' of the hand derivation (f3, d3, the sgn-dependent b3) against central differences.

    At states of a closed-loop Chen run, x4d is differenced along the nominal vector field (8) with
    w = 0: x +- eps f(x), the reference shifted with its own derivatives, z01 +- eps z1, z03 +- eps z3.
    """
    controller = make_controller("bcsm-hinf", overrides={"law.pressure_observer_bandwidth": 0.0})
    assert isinstance(controller, BcsmController)
    c = controller.constants
    model = controller.config.model
    plant = SimulationPlant(SimulationConfig())
    trace = run(plant, chen_reference(), controller, 3.0, progress=False)
    eps = 1e-7
    rates = []
    errors = []
    for k in range(1000, len(trace.t), 7):
        x = (trace.x1[k], trace.x2[k], trace.x3[k], trace.x4[k])
        ref = (trace.r[k], trace.r_d1[k], trace.r_d2[k], trace.r_d3[k], trace.r_d4[k])
        z01, z03 = 1e-5 * math.sin(k), 1e-3 * math.cos(k)  # arbitrary integrals
        z1, z3, g, _, _, x4d_rate = _kernels.transformation(c, z01, z03, 0.0, *x, *ref)
        root = math.sqrt(model.Ps - x[2] if x[3] >= 0.0 else model.Ps + x[2])
        field = (
            x[1],
            (-model.ks * x[0] - model.bd * x[1] + model.La * x[2]) / model.m,
            -model.alpha * x[1] - model.beta * x[2] + model.gamma * root * x[3],
            0.0,  # x4d does not depend on x4 (only through sgn(x4) in x3')
        )
        shifted = []
        for sign in (1.0, -1.0):
            xs = [xi + sign * eps * fi for xi, fi in zip(x, field, strict=True)]
            rs = [ref[i] + sign * eps * ref[i + 1] for i in range(4)] + [ref[4]]
            _, _, gs, _, x4d_s, _ = _kernels.transformation(
                c, z01 + sign * eps * z1, z03 + sign * eps * z3, 0.0, *xs, *rs
            )
            assert np.sign(gs) == np.sign(g)
            shifted.append(x4d_s)
        rates.append(x4d_rate)
        errors.append((shifted[0] - shifted[1]) / (2 * eps) - x4d_rate)
    scale = float(np.max(np.abs(rates)))
    assert scale > 0.1  # m/s: the trajectory exercises the derivative
    assert float(np.max(np.abs(errors))) < 1e-6 * scale


def run_for(controller: Controller, duration: float, disturbance: bool = True) -> dict[str, float]:
    config = SimulationConfig() if disturbance else SimulationConfig(disturbance=NO_DISTURBANCE)
    plant = SimulationPlant(config)
    reference = make_reference(
        load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")), start_position=0.0
    )
    trace = run(plant, reference, controller, duration, progress=False)
    u_max = controller.config.u_max  # type: ignore[attr-defined]
    return tracking_metrics(trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=u_max)


def test_tracks_chen_on_the_simulation_plant_with_the_paper_disturbance() -> None:
    # The benchmark measures 0.035 mm RMS and 0.18 mm max over 20 s (python -m eh_bringup.bench.controller).
    metrics = run_for(make_controller("bcsm-hinf"), 20.0)
    assert metrics["rms_error_m"] < 0.1e-3
    assert metrics["max_error_m"] < 0.5e-3
    assert metrics["u_peak"] <= 0.02


def test_published_law_sampled_at_1_khz_does_not_track() -> None:
    # The finding behind the discrete design: eq. (32) evaluated once per period (benchmark: 112 mm RMS).
    metrics = run_for(make_controller("bcsm-hinf", overrides={"law.kind": "sampled-sign"}), 5.0)
    assert metrics["rms_error_m"] > 10e-3


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
def test_bound_and_anti_windup_while_saturated(kind: str) -> None:
    u_max = 0.002  # the Chen reference needs about 0.0104 at its velocity peaks
    controller = make_controller(kind, overrides={"u_max": u_max})
    plant = SimulationPlant(SimulationConfig())
    reference = chen_reference()
    T = controller.sample_time
    x = plant.state
    saturated_steps = 0
    for k in range(4000):
        before = controller.integral_states if isinstance(controller, BcsmController) else None
        out = controller.step(Measurement(k * T, *map(float, x[:4])), reference.sample(k * T))
        assert math.isfinite(out.u)
        assert abs(out.u) <= u_max
        if out.saturated:
            saturated_steps += 1
            assert abs(out.u) == u_max
            if before is not None:
                assert isinstance(controller, BcsmController)
                assert controller.integral_states == before
        x = plant.step(out.u)
    assert saturated_steps > 100


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
@pytest.mark.parametrize(
    "field", ["piston_position", "piston_velocity", "load_pressure", "spool_position", "r", "r_d2", "r_d4"]
)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_gives_the_safe_command(kind: str, field: str, bad: float) -> None:
    if field == "piston_velocity" and math.isnan(bad):
        pytest.skip(
            "NaN x2 means 'not measured': the law estimates it "
            "(tests/controller/test_controller_estimator.py)"
        )
    controller = make_controller(kind)
    good_m = Measurement(0.0, 0.001, 0.01, 2.0e6, 1e-4)
    good_r = ReferenceSample(0.0, 0.0, 0.02, 0.1, 1.0, 10.0)
    assert controller.step(good_m, good_r).ok
    states = controller.integral_states if isinstance(controller, BcsmController) else None
    if field in ("r", "r_d2", "r_d4"):
        out = controller.step(good_m, dataclasses.replace(good_r, **{field: bad}))
    else:
        out = controller.step(dataclasses.replace(good_m, **{field: bad}), good_r)
    assert out.u == SAFE_COMMAND
    assert not out.ok
    assert field in out.reason
    if isinstance(controller, BcsmController):
        assert controller.integral_states == states
        assert math.isfinite(controller.spool_estimate)
    recovered = controller.step(good_m, good_r)
    assert recovered.ok
    assert math.isfinite(recovered.u)
