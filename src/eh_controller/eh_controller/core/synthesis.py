"""H-infinity Riccati synthesis of the block gains, eqs. (15)-(17) and (25)-(27).

Each block of the integral block-control design is a small linear system

    xi' = A xi + B1 w + B2 v,      output  C xi,

and its virtual control is v = -B2' P xi, with P the symmetric positive
definite, stabilising solution of the H-infinity Riccati equation (17)/(26)

    0 = P A + A' P + C'C + eps I + P (B1 B1' / gamma^2 - B2 B2') P.

The quadratic term is indefinite; scipy's ``solve_continuous_are`` solves it
with an indefinite input weight (the stable invariant subspace of the
balanced Hamiltonian), and the result is checked (symmetric, positive definite, small residual, closed
loops Hurwitz) and any failure raises :class:`SynthesisError` with the
reason. When gamma is too small for a solution to exist, the error gives the
attainable attenuation level found by bisection.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from eh_controller.core.model import DesignModel
from eh_msgs_py.params import ParameterError

FloatArray = npt.NDArray[np.float64]

_RESIDUAL_TOLERANCE = 1e-7
"""Largest accepted |residual| of the Riccati equation, relative to the size of its terms."""


class SynthesisError(ParameterError):
    """The Riccati equation of a block has no acceptable solution; the message says why."""


@dataclass(frozen=True)
class RiccatiSolution:
    """Solution of one H-infinity Riccati equation and its checks.

    P: the stabilising solution; gain: B2' P (the row of the virtual control
    v = -gain xi); poles: eigenvalues of A - B2 B2' P (the nominal closed
    loop, w = 0); residual: largest |entry| of the equation at P, relative.
    """

    P: FloatArray
    gain: tuple[float, ...]
    poles: tuple[complex, ...]
    residual: float


def solve_hinf_riccati(
    A: FloatArray, B1: FloatArray, B2: FloatArray, Q: FloatArray, gamma: float
) -> RiccatiSolution:
    """Solve 0 = P A + A'P + Q + P (B1 B1'/gamma^2 - B2 B2') P for the stabilising P > 0.

    A is n x n, B1 and B2 are n x 1 (column vectors as 1-D or 2-D arrays), Q
    is n x n symmetric positive definite. Raises SynthesisError when the
    Hamiltonian has eigenvalues on the imaginary axis, the stable subspace is
    not a graph, P is not symmetric positive definite, the residual is large
    or A - B2 B2' P is not Hurwitz.
    """
    if not (math.isfinite(gamma) and gamma > 0.0):
        raise SynthesisError(f"gamma: {gamma!r} must be a positive finite attenuation level")
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    b1 = np.asarray(B1, dtype=float).reshape(n, 1)
    b2 = np.asarray(B2, dtype=float).reshape(n, 1)
    Q = np.asarray(Q, dtype=float)
    if not (
        np.all(np.isfinite(A))
        and np.all(np.isfinite(b1))
        and np.all(np.isfinite(b2))
        and np.all(np.isfinite(Q))
    ):
        raise SynthesisError("Riccati data are not finite")
    R = b1 @ b1.T / gamma**2 - b2 @ b2.T
    # solve_continuous_are solves A'P + PA - P B W^-1 B' P + Q = 0; with B = [B2 B1] and the
    # indefinite W = diag(1, -gamma^2), B W^-1 B' = B2 B2' - B1 B1'/gamma^2, i.e. -R. It balances
    # the Hamiltonian, which matters here: the weights span ten decades.
    try:
        P = scipy.linalg.solve_continuous_are(A, np.hstack([b2, b1]), Q, np.diag([1.0, -(gamma**2)]))
    except (np.linalg.LinAlgError, ValueError) as err:
        raise SynthesisError(f"no stabilising solution for gamma = {gamma:g} ({err})") from None
    if not np.all(np.isfinite(P)):
        raise SynthesisError(f"no finite solution for gamma = {gamma:g}")
    asymmetry = float(np.max(np.abs(P - P.T))) / max(float(np.max(np.abs(P))), 1e-300)
    if asymmetry > 1e-6:
        raise SynthesisError(f"the Riccati solution is not symmetric (relative asymmetry {asymmetry:.2g})")
    P = 0.5 * (P + P.T)
    if float(np.min(np.linalg.eigvalsh(P))) <= 0.0:
        raise SynthesisError(
            f"the Riccati solution is not positive definite for gamma = {gamma:g} "
            "(gamma below the attainable level)"
        )
    terms = [P @ A, A.T @ P, Q, P @ R @ P]
    residual_matrix = terms[0] + terms[1] + terms[2] + terms[3]
    size = max(float(np.max(np.abs(t))) for t in terms)
    residual = float(np.max(np.abs(residual_matrix))) / size
    if residual > _RESIDUAL_TOLERANCE:
        raise SynthesisError(f"the Riccati residual {residual:.2g} exceeds {_RESIDUAL_TOLERANCE:g}")
    gain_row = (b2.T @ P).ravel()
    poles = np.linalg.eigvals(A - b2 @ b2.T @ P)
    if float(np.max(poles.real)) >= 0.0:
        raise SynthesisError(f"the closed loop A - B2 B2' P is not Hurwitz (poles {poles})")
    worst_case = np.linalg.eigvals(A + R @ P)
    if float(np.max(worst_case.real)) >= 0.0:
        raise SynthesisError(
            "A + (B1 B1'/gamma^2 - B2 B2') P is not Hurwitz: "
            f"P is not the stabilising solution for gamma = {gamma:g}"
        )
    ordered = sorted((complex(p) for p in poles), key=lambda p: (p.real, p.imag))
    return RiccatiSolution(P, tuple(float(g) for g in gain_row), tuple(ordered), residual)


def attainable_gamma(solve: Callable[[float], object], high: float, low: float = 1e-9) -> float | None:
    """Smallest gamma in [low, high] for which ``solve(gamma)`` succeeds (bisection), or None.

    Assumes, as for the H-infinity problem, that a solution for gamma
    implies one for every larger gamma.
    """

    def feasible(gamma: float) -> bool:
        try:
            solve(gamma)
        except SynthesisError:
            return False
        return True

    if not feasible(high):
        return None
    if feasible(low):
        return low
    for _ in range(60):
        middle = math.sqrt(low * high)
        if feasible(middle):
            high = middle
        else:
            low = middle
        if high / low < 1.0 + 1e-6:
            break
    return high


def _with_attainable_level(
    solve: Callable[[float], RiccatiSolution], gamma: float, block: str
) -> RiccatiSolution:
    try:
        return solve(gamma)
    except SynthesisError as err:
        level = attainable_gamma(solve, high=max(gamma, 1.0) * 1e6)
        hint = "" if level is None else f"; the attainable level is about {level:.4g}, choose gamma above it"
        raise SynthesisError(f"{block}: {err}{hint}") from None


@dataclass(frozen=True)
class Block1Design:
    """Gains of block 1, eq. (16): v1d = -k01 z01 - k1 z1 - k2 z2, and its closed-loop poles (34)."""

    k01: float
    k1: float
    k2: float
    poles: tuple[complex, ...]
    residual: float


@dataclass(frozen=True)
class Block3Design:
    """Gains of block 3, eq. (27): v3d = -k03 z03 - k3 z3, and its closed-loop poles (35)."""

    k03: float
    k3: float
    poles: tuple[complex, ...]
    residual: float


def block1_matrices(model: DesignModel, m01: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """A1, B11, B12, C1 of eq. (15) for xi1 = (z01, z1, z2) and output z1."""
    A1 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-m01, -model.a21, -model.a22]])
    B11 = np.array([[0.0], [0.0], [model.g2]])
    B12 = np.array([[0.0], [0.0], [1.0]])
    C1 = np.array([[0.0, 1.0, 0.0]])
    return A1, B11, B12, C1


def block3_matrices(
    model: DesignModel, k2: float, m03: float, m3: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """A3, B31, B32, C3 of eq. (25) for xi3 = (z03, z3) and output z3."""
    A3 = np.array([[0.0, 1.0], [-m03, -m3]])
    B31 = np.array([[0.0], [k2 * model.g2]])
    B32 = np.array([[0.0], [1.0]])
    C3 = np.array([[0.0, 1.0]])
    return A3, B31, B32, C3


def synthesize_block1(
    model: DesignModel,
    m01: float,
    eps1: float,
    gamma1: float,
    weights: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Block1Design:
    """Solve (17) and return k01, k1, k2 of (16) (v1d = -B12' P xi1).

    The state weight is C1'C1 + eps1 I as in (17) plus diag(weights) on
    (z01, z1, z2): the paper's eps1 I weighs the integral, the error and its
    rate alike, which cannot place the integral pole (see docs/controller.md).
    """
    A1, B11, B12, C1 = block1_matrices(model, m01)
    Q = C1.T @ C1 + eps1 * np.eye(3) + np.diag(weights)

    def solve(gamma: float) -> RiccatiSolution:
        return solve_hinf_riccati(A1, B11, B12, Q, gamma)

    sol = _with_attainable_level(solve, gamma1, "block 1, eq. (17)")
    k01, k1, k2 = sol.gain
    return Block1Design(k01, k1, k2, sol.poles, sol.residual)


def synthesize_block3(
    model: DesignModel,
    k2: float,
    m03: float,
    m3: float,
    eps3: float,
    gamma3: float,
    weights: tuple[float, float] = (0.0, 0.0),
) -> Block3Design:
    """Solve (26) and return k03, k3 of (27) (v3d = -B32' P xi3); B31 carries block 1's k2.

    State weight C3'C3 + eps3 I + diag(weights) on (z03, z3), as for block 1.
    """
    A3, B31, B32, C3 = block3_matrices(model, k2, m03, m3)
    Q = C3.T @ C3 + eps3 * np.eye(2) + np.diag(weights)

    def solve(gamma: float) -> RiccatiSolution:
        return solve_hinf_riccati(A3, B31, B32, Q, gamma)

    sol = _with_attainable_level(solve, gamma3, "block 3, eq. (26)")
    k03, k3 = sol.gain
    return Block3Design(k03, k3, sol.poles, sol.residual)
