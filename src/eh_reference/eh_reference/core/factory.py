"""Build the configured reference generator."""

from __future__ import annotations

import math

from .base import ReferenceGenerator
from .chen import ChenReference
from .config import ReferenceConfig
from .engage import EngagedReference
from .profiles import HoldProfile, MultisineProfile, StepProfile, excitation_components


def make_inner_reference(config: ReferenceConfig, start_time: float = 0.0) -> ReferenceGenerator:
    """The profile ``config.kind`` starting at ``start_time`` [s], without engagement blend."""
    if config.kind == "chen":
        return ChenReference(config, start_time)
    if config.kind == "hold":
        return HoldProfile(config.offset, start_time)
    if config.kind == "step":
        return StepProfile(
            config.offset, config.step_size, config.step_time, config.step_rise_time, start_time
        )
    if config.kind == "sine":
        return MultisineProfile(
            config.offset, (config.amplitude,), (config.frequency,), (config.phase,), start_time
        )
    if config.kind == "multisine":
        return MultisineProfile(
            config.offset,
            config.multisine_amplitudes,
            config.multisine_frequencies,
            config.multisine_phases,
            start_time,
        )
    if config.kind == "excitation":
        amplitudes, frequencies, phases = excitation_components(
            config.excitation_amplitude,
            config.excitation_max_velocity,
            config.excitation_max_acceleration,
            config.excitation_min_frequency,
            config.excitation_max_frequency,
            config.excitation_components,
        )
        return MultisineProfile(config.offset, amplitudes, frequencies, phases, start_time)
    raise ValueError(f"unknown reference kind {config.kind!r}")


def make_reference(
    config: ReferenceConfig, start_position: float = 0.0, start_time: float = 0.0
) -> ReferenceGenerator:
    """The reference the controller tracks, engaged at ``start_time`` [s].

    With ``config.blend_time`` > 0 it starts at ``start_position`` [m] (the
    actuator's position, taken to be at rest) and blends C4-smoothly into
    the profile; with 0 it is the bare profile (``start_position`` unused).
    Samples are defined for ``t >= start_time``.
    """
    if not math.isfinite(start_position):
        raise ValueError(f"start_position must be finite, got {start_position!r}")
    if not math.isfinite(start_time):
        raise ValueError(f"start_time must be finite, got {start_time!r}")
    inner = make_inner_reference(config, start_time)
    if config.blend_time == 0.0:
        return inner
    return EngagedReference(inner, start_position, config.blend_time, start_time)


def profile_bounds(config: ReferenceConfig) -> tuple[float, float] | None:
    """The least and greatest position [m] the profile ``config.kind`` can reach (its bound as
    configured, the engagement blend aside: it starts at the actuator's position); None when it is
    not known in advance (the Chen attractor: chaotic, its peak grows with the record's length)."""
    offset = config.offset
    if config.kind == "hold":
        return offset, offset
    if config.kind == "step":
        return offset + min(0.0, config.step_size), offset + max(0.0, config.step_size)
    if config.kind == "sine":
        return offset - config.amplitude, offset + config.amplitude
    if config.kind == "multisine":
        total = sum(abs(a) for a in config.multisine_amplitudes)
        return offset - total, offset + total
    if config.kind == "excitation":
        return offset - config.excitation_amplitude, offset + config.excitation_amplitude
    return None


__all__ = ["make_inner_reference", "make_reference", "profile_bounds"]
