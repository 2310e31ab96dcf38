"""Baseline: PID on the position error with reference-velocity feedforward.

What a practitioner would put on a servovalve first. The feedforward kff r'
supplies the spool opening the reference velocity needs (flow continuity,
x2 ~ Ka gamma sqrt(Ps - |x3|) u / alpha), the PID corrects the rest. The
derivative acts on the measured velocity error r' - x2 (no differencing; without
a velocity sensor on an estimate, the ``velocity`` section).
Anti-windup: the integral stops while the bound is active. The law itself
is :func:`eh_controller.core._kernels.pid_step`.
"""

from __future__ import annotations

import math

import numpy as np

from eh_controller.core.base import ControlOutput
from eh_controller.core.bcsm import kernels, run_kernel_step
from eh_controller.core.config import PidConfig
from eh_controller.core.estimator import pack_velocity_estimation
from eh_controller.core.model import DesignModel
from eh_msgs_py.params import ParameterError
from eh_msgs_py.samples import Measurement, ReferenceSample


class PidController:
    """u = kff r' + kp e + ki int(e) + kd (r' - x2), |u| <= u_max, e = r - x1 [m]."""

    def __init__(self, config: PidConfig, sample_time: float = 1e-3) -> None:
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            raise ParameterError(f"sample_time: {sample_time!r} must be a positive finite period [s]")
        self._config = config
        self._sample_time = sample_time
        k = kernels()
        c = np.zeros(k.Q_SIZE)
        c[k.Q_KP], c[k.Q_KI], c[k.Q_KD], c[k.Q_KFF] = config.kp, config.ki, config.kd, config.kff
        c[k.Q_UMAX] = config.u_max
        c[k.Q_DT] = sample_time
        # Without a velocity sensor, kd acts on an estimate (the observer uses the nominal model).
        velocity = pack_velocity_estimation(config.velocity, DesignModel(), sample_time)
        c[k.Q_VELOCITY : k.Q_VELOCITY + velocity.size] = velocity
        self._c = c
        self._s = np.zeros(k.T_SIZE)
        self._step = k.pid_step

    @property
    def config(self) -> PidConfig:
        """The configuration the controller was built from."""
        return self._config

    @property
    def sample_time(self) -> float:
        """Control period [s]."""
        return self._sample_time

    @property
    def constants(self) -> np.ndarray:
        """A copy of the packed constants (layout ``_kernels.Q_*``), for compiled closed loops."""
        return self._c.copy()

    def reset(self) -> None:
        """Clear the integral of the error."""
        self._s[:] = 0.0

    def hold(self) -> None:
        """A period without data: the integral is frozen (nothing to do)."""

    def step(self, measurement: Measurement, reference: ReferenceSample) -> ControlOutput:
        """One period: the PID law with feedforward, bounded."""
        return run_kernel_step(self._step, self._c, self._s, measurement, reference)
