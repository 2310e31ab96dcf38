"""Integral block control + H-infinity + sliding mode on a 1 kHz timer (Sec. III-IV).

Notation of the paper: x1 piston position [m], x2 velocity [m/s], x3 load
pressure [Pa], x4 spool position [m]; r and its derivatives r1..r4 come from
the reference generator (exact, no numerical differentiation).

Transformation (Sec. III-A), with the nominal design model (8) and w = 0 in
every cancelled term (w is the only unknown):

    z1 = x1 - r,  z2 = x2 - r1,  z01' = z1                          (11)
    d2 = -a21 r - a22 r1 - r2                                        (12)*
    z3 = b2 x3 + d2 + K01 z01 + k1 z1 + k2 z2,  z03' = z3            (19)
    z3' = F3 + b3(x) x4 - k2 g2 w                                    (21)
    F3  = b2 (-alpha x2 - beta x3) + d2' + K01 z1 + k1 z2 + k2 z2'_n  (21)*
    z4 = b3(x) x4 + F3 + K03 z03 + K3 z3                             (28)
    b3(x) = b2 gamma sqrt(Ps - sgn(x4) x3)                           (23)

(*) the paper lumps -a21 r - a22 r1 into the unknown w and writes f3, d3 in
the z coordinates; they are known, so they are cancelled here, and F3 = f3 +
d3 is evaluated in the measured x (the same function; z2'_n = b2 x3 - a21 x1
- a22 x2 - r2 is the nominal z2'). On z4 = 0 the error obeys (33): block 1
closed by the Riccati gains of (17), block 3 by those of (26).

Step 3 (the 1 kHz departure, docs/controller.md): z4 = b3 (x4 - x4d) with
the desired spool x4d = -(F3 + K03 z03 + K3 z3) / b3, the branch of b3
chosen with sgn(x4d) (so the sign(x4)-dependent gain is consistent with
the spool the law asks for). Its exact time derivative x4d' (from x2', x3'
of the model, r3, r4) gives the drift of z4. The discrete-time equivalent
control places the Sec. IV observer estimate x^4 of the spool so that
z^4[k+1] = contraction z^4[k]; beyond |u| <= u_max the command saturates in
the direction of the equivalent control, which is the discrete-time
counterpart of u = -u0/b4 sign(z4) (32) (Utkin's discrete sliding mode).
``law.kind: sampled-sign`` evaluates (32) as published once per period, to
measure the difference.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType

import numpy as np
import scipy.linalg

from eh_controller.core.base import SAFE_COMMAND, ControlOutput
from eh_controller.core.config import BcsmConfig, SlidingModeLaw
from eh_controller.core.estimator import pack_velocity_estimation
from eh_controller.core.synthesis import Block1Design, Block3Design, synthesize_block1, synthesize_block3
from eh_msgs_py.params import ParameterError
from eh_msgs_py.samples import Measurement, ReferenceSample


def kernels() -> ModuleType:
    """The compiled laws, imported on first use (importing a configuration needs no numba)."""
    from eh_controller.core import _kernels as compiled  # noqa: PLC0415 - defer the numba import

    return compiled


KernelStep = Callable[..., tuple[float, int]]
"""A compiled law: (config, state, x1..x4, r..r4) -> (u, status) with the kernels' status codes."""


def run_kernel_step(
    step: KernelStep,
    config: np.ndarray,
    state: np.ndarray,
    measurement: Measurement,
    reference: ReferenceSample,
) -> ControlOutput:
    """Call a compiled law on one sample and turn its status code into a :class:`ControlOutput`.

    Status codes (``_kernels``): 0 OK, 1 SATURATED, 2 BAD_INPUT, 3 BAD_OUTPUT.
    """
    u, status = step(
        config,
        state,
        measurement.piston_position,
        measurement.piston_velocity,
        measurement.load_pressure,
        measurement.spool_position,
        reference.r,
        reference.r_d1,
        reference.r_d2,
        reference.r_d3,
        reference.r_d4,
    )
    if status == 0:
        return ControlOutput(u)
    if status == 1:
        return ControlOutput(u, saturated=True)
    if status == 2:
        return ControlOutput(SAFE_COMMAND, ok=False, reason=nonfinite_reason(measurement, reference))
    return ControlOutput(
        SAFE_COMMAND, ok=False, reason="the law gave a non-finite value (check the design model)"
    )


def nonfinite_reason(measurement: Measurement, reference: ReferenceSample) -> str:
    """Which inputs are not finite, as one line for diagnostics."""
    names = {
        "piston_position": measurement.piston_position,
        "piston_velocity": measurement.piston_velocity,
        "load_pressure": measurement.load_pressure,
        "spool_position": measurement.spool_position,
        "r": reference.r,
        "r_d1": reference.r_d1,
        "r_d2": reference.r_d2,
        "r_d3": reference.r_d3,
        "r_d4": reference.r_d4,
    }
    bad = [name for name, value in names.items() if not math.isfinite(value)]
    return "non-finite input: " + ", ".join(bad)


def delay_compensated(
    config: BcsmConfig, constants: np.ndarray, sample_time: float
) -> tuple[np.ndarray, np.ndarray, KernelStep, Callable[[np.ndarray, np.ndarray], None]]:
    """Constants, states, step and hold of the law designed for ``config.delay`` (:mod:`.delay`)."""
    from eh_controller.core import delay  # noqa: PLC0415 - defer the numba import

    c = np.zeros(delay.D_SIZE)
    c[: constants.size] = constants
    settings = config.delay
    c[delay.D_PERIODS] = settings.periods
    bandwidth = settings.velocity_observer_bandwidth
    c[delay.D_DOB2_GAIN] = 1.0 - math.exp(-bandwidth * sample_time) if bandwidth > 0.0 else 0.0
    c[delay.D_AN], c[delay.D_BN], c[delay.D_CN] = settings.valve_an, settings.valve_bn, settings.valve_cn
    c[delay.D_FIRST_ORDER_VALVE] = 1.0 if settings.valve == "first-order" else 0.0
    c[delay.D_INV_TAU] = 1.0 / config.model.tau
    # Servovalve (6) over one period with u held: the exponential of the augmented matrix [[A, B], [0, 0]].
    augmented = np.zeros((3, 3))
    augmented[0, 1] = 1.0
    augmented[1, :] = (-settings.valve_an, -settings.valve_bn, settings.valve_cn)
    transition = scipy.linalg.expm(augmented * sample_time)
    c[delay.D_PHI : delay.D_PHI + 4] = transition[:2, :2].ravel()
    c[delay.D_PHI + 4 : delay.D_PHI + 6] = transition[:2, 2]
    return c, np.zeros(delay.E_SIZE), delay.delay_step, delay.delay_hold


def pressure_estimate_bandwidth(law: SlidingModeLaw, sample_time: float) -> float:
    """The pressure-error estimate's bandwidth [rad/s] for the pressure noise (docs/controller.md, sensors).

    The raw one-period estimate carries the x3 noise sigma as sqrt(2) sigma / T; the first-order
    filter of bandwidth wd passes about sqrt(wd T / 2) of it, so its noise stays below
    ``pressure_estimate_noise`` for wd <= T (pressure_estimate_noise / sigma)^2.
    """
    bandwidth = law.pressure_observer_bandwidth
    if law.pressure_noise > 0.0:
        bandwidth = min(bandwidth, sample_time * (law.pressure_estimate_noise / law.pressure_noise) ** 2)
    return bandwidth


class BcsmController:
    """The controller of Sec. III with the Sec. IV observer, for a fixed sample time.

    Built from a validated :class:`BcsmConfig`; when ``gain_source`` is
    ``riccati`` the gains are synthesised here (raising
    :class:`~eh_controller.core.synthesis.SynthesisError` if (17) or (26) has
    no solution). ``block1``/``block3`` give the designs (gains, poles),
    ``gains`` the gains in use (K01, k1, k2, K03, K3).
    """

    def __init__(self, config: BcsmConfig, sample_time: float = 1e-3) -> None:
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            raise ParameterError(f"sample_time: {sample_time!r} must be a positive finite period [s]")
        self._config = config
        self._sample_time = sample_time
        model = config.model
        self.block1: Block1Design | None = None
        self.block3: Block3Design | None = None
        if config.gain_source == "riccati":
            b1, b3 = config.block1, config.block3
            self.block1 = synthesize_block1(model, b1.m01, b1.eps1, b1.gamma1, (b1.q01, b1.q1, b1.q2))
            self.block3 = synthesize_block3(
                model, self.block1.k2, b3.m03, b3.m3, b3.eps3, b3.gamma3, (b3.q03, b3.q3)
            )
            K01 = b1.m01 + self.block1.k01
            k1, k2 = self.block1.k1, self.block1.k2
            K03 = b3.m03 + self.block3.k03
            K3 = b3.m3 + self.block3.k3
        else:
            g = config.gains
            K01, k1, k2, K03, K3 = g.K01, g.k1, g.k2, g.K03, g.K3
        if not config.integral:
            K01 = K03 = 0.0
        self.gains = (K01, k1, k2, K03, K3)
        self._k = kernels()
        k = self._k
        law = config.law
        c = np.zeros(k.C_SIZE)
        c[k.C_A21], c[k.C_A22], c[k.C_B2] = model.a21, model.a22, model.b2
        c[k.C_ALPHA], c[k.C_BETA], c[k.C_GAMMA], c[k.C_PS] = model.alpha, model.beta, model.gamma, model.Ps
        c[k.C_K01], c[k.C_K1], c[k.C_K2], c[k.C_K03], c[k.C_K3] = K01, k1, k2, K03, K3
        c[k.C_FLOOR] = law.pressure_floor
        # The equivalent control aims at x4d one period ahead, plus the lead for the valve lag.
        c[k.C_HORIZON] = sample_time + law.spool_lead
        c[k.C_CONTRACTION] = law.contraction
        c[k.C_UMAX] = config.u_max
        c[k.C_KA_TAU] = model.Ka / model.tau
        # Sec. IV observer x^4' = -(1/tau) x^4 + (Ka/tau) u + l1 (x4 - x^4), exact for a held u, x4.
        rate = 1.0 / model.tau + law.observer_gain
        decay = math.exp(-rate * sample_time)
        c[k.C_DECAY] = decay
        c[k.C_GAIN_U] = (1.0 - decay) / rate * model.Ka / model.tau
        c[k.C_GAIN_Y] = (1.0 - decay) / rate * law.observer_gain
        c[k.C_SIGN_LAW] = 1.0 if law.kind == "sampled-sign" else 0.0
        c[k.C_U0] = law.u0
        c[k.C_INTEGRAL] = 1.0 if config.integral else 0.0
        c[k.C_DT] = sample_time
        bandwidth = pressure_estimate_bandwidth(law, sample_time)
        c[k.C_DOB_GAIN] = 1.0 - math.exp(-bandwidth * sample_time) if bandwidth > 0.0 else 0.0
        velocity = pack_velocity_estimation(config.velocity, model, sample_time)
        c[k.C_VELOCITY : k.C_VELOCITY + velocity.size] = velocity
        self._c = c
        self._s = np.zeros(k.S_SIZE)
        self._step: KernelStep = k.bcsm_step
        self._hold: Callable[[np.ndarray, np.ndarray], None] = k.bcsm_hold
        if config.delay.periods > 0:
            self._c, self._s, self._step, self._hold = delay_compensated(config, c, sample_time)
        self.reset()

    @property
    def config(self) -> BcsmConfig:
        """The configuration the controller was built from."""
        return self._config

    @property
    def sample_time(self) -> float:
        """Control period [s] the law was designed for."""
        return self._sample_time

    @property
    def constants(self) -> np.ndarray:
        """A copy of the packed constants (layout ``_kernels.C_*``), for compiled closed loops."""
        return self._c.copy()

    @property
    def integral_states(self) -> tuple[float, float]:
        """(z01 [m s], z03 [m/s]): the integrals of z1 and z3, eqs. (11), (22)."""
        return float(self._s[self._k.S_Z01]), float(self._s[self._k.S_Z03])

    @property
    def spool_estimate(self) -> float:
        """x^4 [m], the Sec. IV observer's spool estimate for the next period (NaN before the first step)."""
        return float(self._s[self._k.S_SPOOL])

    def reset(self) -> None:
        """Clear the integrals; the observer restarts from the next measured spool position."""
        self._s[:] = 0.0
        self._s[self._k.S_SPOOL] = math.nan
        self._s[self._k.S_LAST_X3] = math.nan

    def hold(self) -> None:
        """A period without data: integrals frozen, the observer follows the safe command."""
        self._hold(self._c, self._s)

    def step(self, measurement: Measurement, reference: ReferenceSample) -> ControlOutput:
        """One period of the law: z1..z4, the discrete control on z4, the bound, the observer."""
        return run_kernel_step(self._step, self._c, self._s, measurement, reference)
