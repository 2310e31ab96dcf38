"""Validated, frozen configurations of the three controllers (YAML presets in ``config/``).

Every field carries its unit and accepted range (:func:`eh_msgs_py.params.spec`);
construction validates, so an invalid gain or design parameter raises
:class:`~eh_msgs_py.params.ParameterError` naming it. Whether the Riccati
equations have a solution is checked when the controller is built
(:func:`eh_controller.core.registry.build_controller`).
"""

from __future__ import annotations

from dataclasses import dataclass

from eh_controller.core.model import DesignModel
from eh_msgs_py.params import ParameterError, spec, validate_fields

LAW_KINDS = ("discrete", "sampled-sign")
"""Sliding-mode law on z4: the 1 kHz design (``discrete``) or eq. (32) sampled as is (``sampled-sign``)."""

VELOCITY_SOURCES = ("measured", "observer", "levant")
"""Where the law's x2 comes from when the measurement has none (NaN), or always with ``always``:
``measured`` (none: a missing x2 is a bad input), the model-based ``observer`` or Levant's
differentiator ``levant`` (``core/_estimator.py``, docs/controller.md "Sensors and estimation")."""

GAIN_SOURCES = ("riccati", "explicit")
"""Where the block gains come from: the H-infinity Riccati equations (17), (26), or given values."""


@dataclass(frozen=True)
class Block1Synthesis:
    """Design parameters of block 1, eqs. (15)-(17): xi1 = (z01, z1, z2)."""

    m01: float = spec(0.0, unit="1/s^3", low=0.0, description="m01 of (13): -m01 z01 placed in A1")
    eps1: float = spec(1.0, unit="-", low=0.0, low_inclusive=False, description="epsilon1 of (17)")
    gamma1: float = spec(
        0.1,
        unit="-",
        low=0.0,
        low_inclusive=False,
        description="attenuation level gamma1 of (17), (18), in (17)'s scaling; attainable above 1/m",
    )
    q01: float = spec(0.0, unit="1/(m s)^2", low=0.0, description="added weight on z01 (departure, see docs)")
    q1: float = spec(0.0, unit="1/m^2", low=0.0, description="added weight on z1 (departure, see docs)")
    q2: float = spec(0.0, unit="s^2/m^2", low=0.0, description="added weight on z2 (departure, see docs)")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class Block3Synthesis:
    """Design parameters of block 3, eqs. (25)-(27): xi3 = (z03, z3)."""

    m03: float = spec(0.0, unit="1/s^2", low=0.0, description="m03 of (22)")
    m3: float = spec(0.0, unit="1/s", low=0.0, description="m3 of (22)")
    eps3: float = spec(1.0, unit="-", low=0.0, low_inclusive=False, description="epsilon3 of (26)")
    gamma3: float = spec(
        1.0,
        unit="-",
        low=0.0,
        low_inclusive=False,
        description="attenuation level gamma3 of (26); attainable above k2/m",
    )
    q03: float = spec(0.0, unit="-", low=0.0, description="added weight on z03 (departure, see docs)")
    q3: float = spec(0.0, unit="-", low=0.0, description="added weight on z3 (departure, see docs)")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class BlockGains:
    """Block gains used as given (``gain_source: explicit``), eqs. (19) and (28).

    K01 = m01 + k01, K03 = m03 + k03, K3 = k3 + m3 as the paper groups them.
    """

    K01: float = spec(0.0, unit="1/s^3", low=0.0, description="m01 + k01: gain on z01 in (19)")
    k1: float = spec(0.0, unit="1/s^2", low=0.0, description="k1: gain on z1 in (19)")
    k2: float = spec(0.0, unit="1/s", low=0.0, description="k2: gain on z2 in (19)")
    K03: float = spec(0.0, unit="1/s^2", low=0.0, description="m03 + k03: gain on z03 in (28)")
    K3: float = spec(1.0, unit="1/s", low=0.0, low_inclusive=False, description="k3 + m3: gain on z3 in (28)")

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SlidingModeLaw:
    """The control on the sliding variable z4 and the spool observer of Sec. IV."""

    kind: str = spec(
        "discrete",
        choices=LAW_KINDS,
        description="discrete: discrete-time equivalent control on z4, saturated (the 1 kHz design); "
        "sampled-sign: u = -u0/b4(x) sign(z4) of eq. (32) evaluated once per period",
    )
    u0: float = spec(
        6.5e7,
        unit="m/s^4",
        low=0.0,
        low_inclusive=False,
        description="u0 of (9), (32): sampled-sign amplitude (bound on b4 u, the rate of z4)",
    )
    observer_gain: float = spec(10.0, unit="1/s", low=0.0, description="l1 of the Sec. IV spool observer")
    contraction: float = spec(
        0.0,
        unit="-",
        low=0.0,
        high=1.0,
        high_inclusive=False,
        description="discrete law: z4[k+1] = contraction * z4[k] on the observer (0: deadbeat)",
    )
    spool_lead: float = spec(
        0.0,
        unit="s",
        low=0.0,
        high=0.01,
        description="discrete law: extra prediction of the desired spool for the lag the design model omits",
    )
    pressure_observer_bandwidth: float = spec(
        0.0,
        unit="rad/s",
        low=0.0,
        description="bandwidth of the estimate of the pressure-equation error (alpha, gamma, beta "
        "mismatch) added to the cancellation; 0: off (the paper)",
    )
    pressure_noise: float = spec(
        0.0,
        unit="Pa",
        low=0.0,
        description="std of the x3 reading's error (a driver's FluidPressure.variance is its square); "
        "lowers the pressure-error estimate's bandwidth (docs/controller.md, sensors); 0: clean",
    )
    pressure_estimate_noise: float = spec(
        1.0e7,
        unit="Pa/s",
        low=0.0,
        low_inclusive=False,
        description="admissible noise std of the pressure-error estimate: its bandwidth is at most "
        "T (this / pressure_noise)^2 (1e7 Pa/s = alpha times 0.66 mm/s)",
    )
    pressure_floor: float = spec(
        1.0e5,
        unit="Pa",
        low=0.0,
        low_inclusive=False,
        description="lower bound on Ps -/+ x3 under the square root of b3, b4 (keeps 1/b4 finite)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


MAX_DELAY_PERIODS = 8
"""Largest command delay the delay-compensated law is built for [control periods]."""

PREDICTION_VALVES = ("second-order", "first-order")
"""The servovalve model of the delay law's prediction: eq. (6) or the design model's eq. (7)."""


@dataclass(frozen=True)
class DelayCompensation:
    """The law designed for a known command delay (docs/controller.md, "A law for a driver's delay").

    A hardware driver with a read-update-write cycle applies the command computed from the sample at
    t_k at the next period boundary or later. With ``periods`` = d > 0 the law predicts, with the
    design model (8), the state at t_k + d T over the d commands still pending, and answers that
    state and the reference at that instant; 0 is the plain law.
    """

    periods: int = spec(
        0,
        unit="periods",
        low=0,
        high=MAX_DELAY_PERIODS,
        description="command delay the law is designed for, whole control periods (0: no prediction)",
    )
    velocity_observer_bandwidth: float = spec(
        0.0,
        unit="rad/s",
        low=0.0,
        description="bandwidth of the estimate of the velocity-equation error (the unknown force w / m "
        "of (8)) used in the prediction only; 0: the prediction takes w = 0",
    )
    valve: str = spec(
        "second-order",
        choices=PREDICTION_VALVES,
        description="the valve the prediction uses: second-order (6) with an, bn, cn (the paper's "
        "simulation valve) or first-order (7) with the design model's Ka, tau; pick the one the rig has",
    )
    valve_an: float = spec(
        2.5676e5,
        unit="1/s^2",
        low=0.0,
        low_inclusive=False,
        description="an of the servovalve (6) the prediction uses: x4'' = -an x4 - bn x4' + cn u",
    )
    valve_bn: float = spec(
        625.29, unit="1/s", low=0.0, low_inclusive=False, description="bn of the servovalve (6)"
    )
    valve_cn: float = spec(
        2.4315e5, unit="1/s^2", low=0.0, low_inclusive=False, description="cn of the servovalve (6)"
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class VelocityEstimation:
    """The piston-velocity estimate the law uses when x2 is not measured (or not trusted)."""

    source: str = spec(
        "observer",
        choices=VELOCITY_SOURCES,
        description="estimator of x2 when the measurement has none (NaN): observer (design model) "
        "or levant (robust exact differentiator); measured: none, a missing x2 is a bad input",
    )
    always: bool = spec(False, description="estimate x2 even when it is measured (a noisy tachometer)")
    observer_bandwidth: float = spec(
        600.0,
        unit="rad/s",
        low=0.0,
        low_inclusive=False,
        description="observer: poles at this radius (Butterworth pattern), continuous-time",
    )
    levant_lipschitz: float = spec(
        2000.0,
        unit="m/s^3",
        low=0.0,
        low_inclusive=False,
        description="levant: L, the assumed bound on the third derivative of x1 (Chen reference: ~1000)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class BcsmConfig:
    """Integral block control + H-infinity + sliding mode (Sec. III), or the ref. [13] design.

    ``integral: false`` with explicit gains is the block-control sliding-mode
    design of ref. [13]: no integral blocks z01, z03, no Riccati equations.
    """

    u_max: float = spec(
        0.01, unit="-", low=0.0, low_inclusive=False, description="bound |u| <= u_max on the servovalve input"
    )
    integral: bool = spec(True, description="use the integral states z01, z03 (false: ref. [13])")
    gain_source: str = spec(
        "riccati", choices=GAIN_SOURCES, description="riccati: (17), (26); explicit: gains"
    )
    model: DesignModel = spec(DesignModel(), description="the controller's nominal design model, eq. (8)")
    block1: Block1Synthesis = spec(Block1Synthesis(), description="design of block 1 (gain_source riccati)")
    block3: Block3Synthesis = spec(Block3Synthesis(), description="design of block 3 (gain_source riccati)")
    gains: BlockGains = spec(BlockGains(), description="block gains (gain_source explicit)")
    law: SlidingModeLaw = spec(SlidingModeLaw(), description="control on z4 and the spool observer")
    velocity: VelocityEstimation = spec(
        VelocityEstimation(), description="x2 estimate when the piston velocity is not measured"
    )
    delay: DelayCompensation = spec(
        DelayCompensation(), description="compensation of a known command delay (a driver's cycle)"
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.integral and self.gain_source == "riccati":
            raise ParameterError("gain_source: the Riccati design needs the integral blocks (integral: true)")


@dataclass(frozen=True)
class PidConfig:
    """PID on the position error with reference-velocity feedforward.

    u = kff r' + kp e + ki int(e) + kd (r' - x2), e = r - x1; the derivative
    uses the measured velocity (no differentiation of a noisy signal).
    """

    u_max: float = spec(
        0.01, unit="-", low=0.0, low_inclusive=False, description="bound |u| <= u_max on the servovalve input"
    )
    kp: float = spec(1.0, unit="1/m", low=0.0, description="proportional gain")
    ki: float = spec(0.0, unit="1/(m s)", low=0.0, description="integral gain")
    kd: float = spec(0.0, unit="s/m", low=0.0, description="derivative gain (on the velocity error)")
    kff: float = spec(0.0, unit="s/m", low=0.0, description="reference-velocity feedforward gain")
    velocity: VelocityEstimation = spec(
        VelocityEstimation(),
        description="x2 estimate when the piston velocity is not measured (observer: nominal design model)",
    )

    def __post_init__(self) -> None:
        validate_fields(self)


ControllerConfig = BcsmConfig | PidConfig
"""Any controller configuration; ``u_max`` is common to all."""
