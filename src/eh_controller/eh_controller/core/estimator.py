"""Piston-velocity estimation for a rig without a velocity sensor (pure: numpy/scipy, no rclpy).

:func:`pack_velocity_estimation` turns a validated
:class:`~eh_controller.core.config.VelocityEstimation` into the constants
block the compiled laws carry (``_estimator.E_*``): the law then estimates
x2 itself whenever a measurement arrives without one (NaN), so the node
passes what it received and nothing more. :class:`VelocityEstimator` runs
the same kernel on its own (tests, analysis).

The observer's design (docs/controller.md, "Sensors and estimation"): the
mechanical part of (8) with the unknown force as a state,

    xi = (x1, x2, d),  xi' = A xi + B x3,  y = x1,  d = -g2 w (constant between updates)
    A = [[0, 1, 0], [-a21, -a22, 1], [0, 0, 0]],  B = (0, b2, 0)'

discretised exactly for x3 held over the period T (``scipy.linalg.expm`` of
the augmented matrix), the predictor gain placed by
``scipy.signal.place_poles`` at exp(s T) of the Butterworth pattern
s = wo (-1, -1/2 +- j sqrt(3)/2), and used in the filtered form
xi[k|k] = xi[k|k-1] + M (x1[k] - x1^[k|k-1]), M = Ad^-1 L.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm

from eh_controller.core import _estimator as kernel
from eh_controller.core.config import VelocityEstimation
from eh_controller.core.model import DesignModel

FloatArray = npt.NDArray[np.float64]

LEVANT_COEFFICIENTS = (2.0, 2.12, 1.1)
"""lambda_2, lambda_1, lambda_0 of the second-order differentiator, non-recursive form (Levant 2003)."""

_SOURCES = {"measured": kernel.KIND_MEASURED, "observer": kernel.KIND_OBSERVER, "levant": kernel.KIND_LEVANT}


def observer_matrices(
    model: DesignModel, bandwidth: float, sample_time: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(Ad, Bd, M) of the velocity observer: transition, x3 input [m^2/kg per Pa held], filtered gain."""
    a = np.array([[0.0, 1.0, 0.0], [-model.a21, -model.a22, 1.0], [0.0, 0.0, 0.0]])
    b = np.array([0.0, model.b2, 0.0])
    augmented = np.zeros((4, 4))
    augmented[:3, :3] = a * sample_time
    augmented[:3, 3] = b * sample_time
    phi = expm(augmented)
    ad, bd = phi[:3, :3], phi[:3, 3]
    c = np.array([[1.0, 0.0, 0.0]])
    s = bandwidth * np.array(
        [-1.0, complex(-0.5, math.sqrt(3.0) / 2.0), complex(-0.5, -math.sqrt(3.0) / 2.0)]
    )
    # scipy.signal only here: importing it costs about 1 s of CPU, which every process that merely
    # loads the controller package (eh-bringup's check before start) would pay.
    from scipy.signal import place_poles  # noqa: PLC0415

    placed = place_poles(ad.T, c.T, np.exp(s * sample_time))
    gain = placed.gain_matrix.T[:, 0]
    return ad, bd, np.linalg.solve(ad, gain)


def pack_velocity_estimation(
    config: VelocityEstimation, model: DesignModel, sample_time: float
) -> FloatArray:
    """The constants block (``_estimator.E_SIZE`` values) of ``config`` for a law at ``sample_time`` [s]."""
    block = np.zeros(kernel.E_SIZE)
    block[kernel.E_KIND] = _SOURCES[config.source]
    block[kernel.E_ALWAYS] = 1.0 if config.always and config.source != "measured" else 0.0
    block[kernel.E_DT] = sample_time
    lipschitz = config.levant_lipschitz
    l2, l1, l0 = LEVANT_COEFFICIENTS
    block[kernel.E_LEVANT0] = l2 * lipschitz ** (1.0 / 3.0)
    block[kernel.E_LEVANT1] = l1 * lipschitz ** (2.0 / 3.0)
    block[kernel.E_LEVANT2] = l0 * lipschitz
    ad, bd, gain = observer_matrices(model, config.observer_bandwidth, sample_time)
    block[kernel.E_AD : kernel.E_AD + 9] = ad.ravel()
    block[kernel.E_BD : kernel.E_BD + 3] = bd
    block[kernel.E_M : kernel.E_M + 3] = gain
    return block


class VelocityEstimator:
    """The laws' x2 estimator on its own: one :meth:`update` per control period."""

    def __init__(
        self, config: VelocityEstimation, model: DesignModel | None = None, sample_time: float = 1e-3
    ) -> None:
        self._c = pack_velocity_estimation(config, model or DesignModel(), sample_time)
        self._s = np.zeros(kernel.V_SIZE)

    def reset(self) -> None:
        """Start again from the next position, at rest."""
        self._s[:] = 0.0

    def update(self, x1: float, x2: float = math.nan, x3: float = 0.0) -> float:
        """x2 [m/s] for this period from x1 [m], the measured x2 (NaN: none) and x3 [Pa]."""
        return float(kernel.velocity(self._c, 0, self._s, 0, x1, x2, x3))
