"""Parameters of the reference generator (Chen attractor of eq. (10) and test profiles).

One frozen dataclass, validated at construction and loaded from
``src/eh_reference/config/reference.yaml``. The Chen attractor is given in
its own (dimensionless) state units and scaled to metres by ``chen_scale``
(the paper multiplies all three states by 0.002 to fit the actuator stroke).
"""

from __future__ import annotations

from dataclasses import dataclass

from eh_msgs_py.params import ParameterError, spec, validate_fields

KINDS = ("chen", "hold", "step", "sine", "multisine", "excitation")
"""Accepted values of :attr:`ReferenceConfig.kind`."""


@dataclass(frozen=True)
class ReferenceConfig:
    """What the reference generator produces, and how.

    Every profile is added to ``offset`` [m]; every profile starts at the
    generator's start time (``tau = t - start_time`` below) and, when
    ``blend_time`` > 0, is blended in from the actuator's position at start.
    """

    kind: str = spec(
        "chen", choices=KINDS, description="reference profile: Chen attractor (eq. 10) or a test profile"
    )
    offset: float = spec(0.0, unit="m", low=-0.5, high=0.5, description="position added to every profile")
    blend_time: float = spec(
        1.0,
        unit="s",
        low=0.0,
        high=60.0,
        description="engagement: time to blend from the start position into the profile (0: no blend, jump)",
    )
    chen_a: float = spec(
        35.0, unit="1/s", low=0.0, low_inclusive=False, description="Chen parameter a of eq. (10)"
    )
    chen_b: float = spec(
        3.0, unit="1/s", low=0.0, low_inclusive=False, description="Chen parameter b of eq. (10)"
    )
    chen_c: float = spec(
        28.0, unit="1/s", low=0.0, low_inclusive=False, description="Chen parameter c of eq. (10)"
    )
    chen_scale: float = spec(
        0.002, unit="m", low=0.0, high=1.0, low_inclusive=False, description="metres per Chen state unit"
    )
    chen_seed: tuple[float, float, float] = spec(
        (-10.0, 0.0, 37.0),
        unit="-",
        low=-1000.0,
        high=1000.0,
        description="Chen state (r, y, z) where the warm-up starts, in unscaled attractor units",
    )
    chen_warm_up_time: float = spec(
        20.0,
        unit="s",
        low=0.0,
        high=10000.0,
        description="integration time from the seed before the reference starts (leaves the transient)",
    )
    chen_step: float = spec(
        1e-4,
        unit="s",
        low=0.0,
        high=1e-3,
        low_inclusive=False,
        description="internal fixed step of the classical RK4 integration of eq. (10)",
    )
    amplitude: float = spec(0.01, unit="m", low=0.0, high=0.5, description="sine: amplitude")
    frequency: float = spec(
        1.0, unit="Hz", low=0.0, high=100.0, low_inclusive=False, description="sine: frequency"
    )
    phase: float = spec(0.0, unit="rad", low=-10.0, high=10.0, description="sine: phase at tau = 0")
    step_size: float = spec(0.01, unit="m", low=-0.5, high=0.5, description="step: height of the step")
    step_time: float = spec(
        0.5, unit="s", low=0.0, high=10000.0, description="step: tau where the rise begins"
    )
    step_rise_time: float = spec(
        0.05,
        unit="s",
        low=0.0,
        high=100.0,
        low_inclusive=False,
        description="step: duration of the C4-smooth (degree-9 smoothstep) rise",
    )
    multisine_frequencies: tuple[float, ...] = spec(
        (0.5, 1.3, 2.9),
        unit="Hz",
        low=0.0,
        high=100.0,
        low_inclusive=False,
        description="multisine: frequency of each component",
    )
    multisine_amplitudes: tuple[float, ...] = spec(
        (0.01, 0.005, 0.002),
        unit="m",
        low=-0.5,
        high=0.5,
        description="multisine: amplitude of each component (same length as the frequencies)",
    )
    multisine_phases: tuple[float, ...] = spec(
        (0.0, 0.0, 0.0),
        unit="rad",
        low=-10.0,
        high=10.0,
        description="multisine: phase of each component at tau = 0 (same length as the frequencies)",
    )

    excitation_amplitude: float = spec(
        0.035,
        unit="m",
        low=0.0,
        high=0.5,
        low_inclusive=False,
        description="excitation: bound on |r - offset| (keep it inside the stroke)",
    )
    excitation_max_velocity: float = spec(
        0.3,
        unit="m/s",
        low=0.0,
        high=10.0,
        low_inclusive=False,
        description="excitation: bound on |r'| (the valve flow it needs; the Chen reference peaks at 0.88)",
    )
    excitation_max_acceleration: float = spec(
        10.0,
        unit="m/s^2",
        low=0.0,
        high=1000.0,
        low_inclusive=False,
        description="excitation: bound on |r''| (the force it needs; the Chen reference peaks at 23)",
    )
    excitation_min_frequency: float = spec(
        0.2,
        unit="Hz",
        low=0.01,
        high=100.0,
        description="excitation: lowest component; the signal repeats with this period",
    )
    excitation_max_frequency: float = spec(
        10.0,
        unit="Hz",
        low=0.01,
        high=200.0,
        description="excitation: highest component (harmonics of the lowest, log-spaced)",
    )
    excitation_components: int = spec(
        16, unit="-", low=1, high=200, description="excitation: number of sine components"
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.excitation_max_frequency < self.excitation_min_frequency:
            raise ParameterError(
                f"excitation_max_frequency: {self.excitation_max_frequency:g} Hz is below "
                f"excitation_min_frequency {self.excitation_min_frequency:g} Hz"
            )
        if abs(self.offset) + self.excitation_amplitude > 0.5:
            raise ParameterError(
                f"excitation_amplitude: |offset| + amplitude = "
                f"{abs(self.offset) + self.excitation_amplitude:g} m leaves the +-0.5 m range"
            )
        if len(self.chen_seed) != 3:
            raise ParameterError(f"chen_seed: expected 3 numbers (r, y, z), got {len(self.chen_seed)}")
        count = len(self.multisine_frequencies)
        for name in ("multisine_amplitudes", "multisine_phases"):
            if len(getattr(self, name)) != count:
                raise ParameterError(
                    f"{name}: expected {count} values, one per entry of multisine_frequencies, "
                    f"got {len(getattr(self, name))}"
                )
        if self.kind == "multisine" and count == 0:
            raise ParameterError("multisine_frequencies: kind 'multisine' needs at least one component")


__all__ = ["KINDS", "ReferenceConfig"]
