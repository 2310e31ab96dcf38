"""The x2 estimators (observer, Levant's differentiator) against analytic signals, and in the laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eh_controller.core import _kernels
from eh_controller.core.bcsm import BcsmController, pressure_estimate_bandwidth
from eh_controller.core.config import SlidingModeLaw, VelocityEstimation
from eh_controller.core.estimator import VelocityEstimator, observer_matrices
from eh_controller.core.model import DesignModel
from eh_controller.core.registry import CONTROLLER_KINDS, make_controller
from eh_msgs_py.samples import Measurement, ReferenceSample

MODEL = DesignModel()
AMPLITUDE = 0.02  # [m]
OMEGA = 2.0 * math.pi * 2.0  # [rad/s]


def _motion(t: float) -> tuple[float, float, float]:
    """x1, x2, x2' of x1 = A sin(w t) [m, m/s, m/s^2]."""
    return (
        AMPLITUDE * math.sin(OMEGA * t),
        AMPLITUDE * OMEGA * math.cos(OMEGA * t),
        -AMPLITUDE * OMEGA**2 * math.sin(OMEGA * t),
    )


def _pressure(x1: float, x2: float, acceleration: float, force: float) -> float:
    """The x3 [Pa] that gives this motion under (8) with the external force w [N]."""
    return (acceleration + MODEL.a21 * x1 + MODEL.a22 * x2 + MODEL.g2 * force) / MODEL.b2


def _errors(estimator: VelocityEstimator, period: float, seconds: float, force: float = 0.0) -> np.ndarray:
    errors = []
    for k in range(round(seconds / period)):
        x1, x2, acceleration = _motion(k * period)
        errors.append(estimator.update(x1, math.nan, _pressure(x1, x2, acceleration, force)) - x2)
    return np.asarray(errors)


def test_observer_poles_are_placed_where_asked() -> None:
    ad, _, gain = observer_matrices(MODEL, 600.0, 1e-3)
    # Predictor error dynamics Ad - Ad M C.
    closed = ad - np.outer(ad @ gain, [1.0, 0.0, 0.0])
    radii = np.sort(np.abs(np.linalg.eigvals(closed)))
    np.testing.assert_allclose(radii, np.sort(np.abs(np.exp(600.0 * 1e-3 * np.array([-1.0, -0.5, -0.5])))))


@pytest.mark.parametrize("force", [0.0, 1500.0])
def test_observer_follows_the_design_model_and_learns_a_constant_force(force: float) -> None:
    errors = _errors(VelocityEstimator(VelocityEstimation(source="observer")), 1e-3, 3.0, force)
    # x2 peaks at 0.25 m/s; after 0.1 s the error is that of holding x3 over a period (< 0.1 mm/s).
    assert np.max(np.abs(errors[100:])) < 1e-4
    # The estimate does not start right: the force is learnt, not known.
    if force:
        assert np.max(np.abs(errors[:50])) > 1e-3


def test_levant_differentiator_converges_and_its_error_shrinks_with_the_period() -> None:
    # L bounds |x1'''| = A w^3 = 40 m/s^3 here; the discrete differentiator's error is O(L T^2).
    estimation = VelocityEstimation(source="levant", levant_lipschitz=100.0)
    coarse = _errors(VelocityEstimator(estimation, sample_time=1e-3), 1e-3, 3.0)
    fine = _errors(VelocityEstimator(estimation, sample_time=2.5e-4), 2.5e-4, 3.0)
    coarse_error = np.max(np.abs(coarse[1000:]))
    fine_error = np.max(np.abs(fine[4000:]))
    assert coarse_error < 2e-3  # 0.8 % of the 0.25 m/s peak
    assert fine_error < coarse_error / 4.0  # T / 4: at least 4x better (ideally 16x)


def test_measured_velocity_is_used_unless_always_is_set() -> None:
    measured = VelocityEstimator(VelocityEstimation(source="observer"))
    assert measured.update(0.001, 0.123, 1e5) == 0.123
    always = VelocityEstimator(VelocityEstimation(source="observer", always=True))
    assert always.update(0.001, 0.123, 1e5) != 0.123
    none = VelocityEstimator(VelocityEstimation(source="measured"))
    assert math.isnan(none.update(0.001, math.nan, 1e5))


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
def test_laws_estimate_a_missing_velocity_and_refuse_without_an_estimator(kind: str) -> None:
    m = Measurement(0.0, 0.001, math.nan, 2.0e6, 1e-4)
    r = ReferenceSample(0.0, 0.0, 0.02, 0.1, 1.0, 10.0)
    out = make_controller(kind).step(m, r)
    assert out.ok
    assert math.isfinite(out.u)
    refused = make_controller(kind, overrides={"velocity.source": "measured"}).step(m, r)
    assert not refused.ok
    assert "piston_velocity" in refused.reason


def test_pressure_estimate_bandwidth_follows_the_pressure_noise() -> None:
    law = SlidingModeLaw(pressure_observer_bandwidth=3000.0)
    assert pressure_estimate_bandwidth(law, 1e-3) == 3000.0
    noisy = SlidingModeLaw(
        pressure_observer_bandwidth=3000.0, pressure_noise=3.5e4, pressure_estimate_noise=1e7
    )
    assert pressure_estimate_bandwidth(noisy, 1e-3) == pytest.approx(1e-3 * (1e7 / 3.5e4) ** 2)
    controller = make_controller("bcsm-hinf", overrides={"law.pressure_noise": 1e5})
    assert isinstance(controller, BcsmController)
    # Filter gain of wd = 1e-3 (1e7 / 1e5)^2 = 10 rad/s.
    assert controller.constants[_kernels.C_DOB_GAIN] == pytest.approx(1.0 - math.exp(-10.0 * 1e-3))
