"""H-infinity Riccati synthesis of the block gains, eqs. (17) and (26)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.linalg

from eh_controller.core.model import DesignModel
from eh_controller.core.synthesis import (
    SynthesisError,
    block1_matrices,
    solve_hinf_riccati,
    synthesize_block1,
    synthesize_block3,
)
from eh_msgs_py.params import ParameterError


def scalar_solution(a: float, b1: float, b2: float, q: float, gamma: float) -> float:
    """By hand: 2 a P + q + (b1^2/gamma^2 - b2^2) P^2 = 0, stabilising root P = (a + sqrt(a^2 + c q)) / c."""
    c = b2**2 - b1**2 / gamma**2
    return (a + math.sqrt(a * a + c * q)) / c


@pytest.mark.parametrize(
    ("a", "b1", "b2", "q", "gamma"), [(1.0, 1.0, 1.0, 1.0, 2.0), (-3.0, 0.5, 2.0, 7.0, 0.4)]
)
def test_scalar_case_matches_the_hand_solution(
    a: float, b1: float, b2: float, q: float, gamma: float
) -> None:
    sol = solve_hinf_riccati(np.array([[a]]), np.array([b1]), np.array([b2]), np.array([[q]]), gamma)
    expected = scalar_solution(a, b1, b2, q, gamma)
    assert sol.P[0, 0] == pytest.approx(expected, rel=1e-10)
    assert sol.gain[0] == pytest.approx(b2 * expected, rel=1e-10)
    # Nominal closed loop a - b2^2 P.
    assert sol.poles[0].real == pytest.approx(a - b2 * b2 * expected, rel=1e-10)


def test_scalar_case_below_the_attainable_level_is_rejected_with_the_level() -> None:
    # a = b1 = b2 = q = 1: a positive definite stabilising P needs b2^2 - b1^2/gamma^2 > 0, gamma > 1.
    with pytest.raises(SynthesisError):
        solve_hinf_riccati(np.array([[1.0]]), np.array([1.0]), np.array([1.0]), np.array([[1.0]]), 0.9)
    model = DesignModel()
    # Block 1: B11 = B12 / m, so the attainable level is 1/m.
    with pytest.raises(SynthesisError, match="attainable level") as info:
        synthesize_block1(model, 0.0, 1.0, 0.9 / model.m, (1e10, 1e6, 1.0))
    level = float(re.findall(r"attainable level is about ([0-9.eE+-]+)", str(info.value))[0])
    assert level == pytest.approx(1.0 / model.m, rel=1e-3)
    assert isinstance(info.value, ParameterError)
    synthesize_block1(model, 0.0, 1.0, 1.1 / model.m, (1e10, 1e6, 1.0))


def test_block1_solution_satisfies_17_and_matches_an_independent_solver() -> None:
    model = DesignModel()
    weights = (2.44e14, 3.9e8, 625.0)
    gamma1 = 0.1
    design = synthesize_block1(model, 5.0, 1.0, gamma1, weights)
    A1, B11, B12, C1 = block1_matrices(model, 5.0)
    Q = C1.T @ C1 + np.eye(3) + np.diag(weights)
    # Independent route: B11 = B12 / m, so (17) is an LQR equation with R = 1 / (1 - 1/(m gamma1)^2).
    scale = 1.0 - (model.g2 / gamma1) ** 2
    P_lqr = scipy.linalg.solve_continuous_are(A1, B12, Q, np.array([[1.0 / scale]]))
    gains = (B12.T @ P_lqr).ravel()
    assert (design.k01, design.k1, design.k2) == pytest.approx(tuple(gains), rel=1e-6)
    P = P_lqr
    residual = P @ A1 + A1.T @ P + Q + P @ (B11 @ B11.T / gamma1**2 - B12 @ B12.T) @ P
    assert np.max(np.abs(residual)) < 1e-6 * np.max(np.abs(Q))
    assert all(p.real < 0.0 for p in design.poles)
    expected_poles = np.linalg.eigvals(A1 - B12 @ B12.T @ P)
    assert sorted(abs(p) for p in design.poles) == pytest.approx(
        sorted(abs(p) for p in expected_poles), rel=1e-6
    )


def test_block3_attainable_level_is_k2_over_m() -> None:
    model = DesignModel()
    k2 = 480.0
    with pytest.raises(SynthesisError, match="attainable level"):
        synthesize_block3(model, k2, 0.0, 0.0, 1.0, 0.95 * k2 / model.m, (1e8, 1e4))
    design = synthesize_block3(model, k2, 0.0, 0.0, 1.0, 1.05 * k2 / model.m, (1e8, 1e4))
    assert design.k03 > 0.0
    assert design.k3 > 0.0
    assert all(p.real < 0.0 for p in design.poles)


def test_non_finite_gamma_is_rejected() -> None:
    with pytest.raises(SynthesisError, match="gamma"):
        solve_hinf_riccati(np.array([[1.0]]), np.array([1.0]), np.array([1.0]), np.array([[1.0]]), math.nan)
