"""The whole identification of a run's arrays: the three fits, their statistics, the trust flags."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from eh_bag.identify.checks import check_arrays
from eh_bag.identify.mechanics import MECHANICS, fit_mechanics
from eh_bag.identify.plantfile import base_values
from eh_bag.identify.pressure import PRESSURE, fit_pressure
from eh_bag.identify.signals import STICK_MARGIN, complete_rows, friction_velocity, noise_level, slip_mask
from eh_bag.identify.trust import flag_fit_quality, flag_unexcited, wrap_phase
from eh_bag.identify.types import UNITS, Estimate, Identification, RunArrays
from eh_bag.identify.valve import VALVE_FIRST, VALVE_SECOND, fit_valve, segments


def identify_arrays(data: RunArrays, base: dict[str, Any], two_stage: bool = True) -> Identification:
    """Identify the plant from ``data`` with the base plant file ``base`` (a plant.yaml mapping).

    ``two_stage`` False: plain least squares instead of the two-stage fit (for the benchmark's
    comparison). The base file supplies the piston area, the supply pressure and the
    stick-band half-width (not identified), the start values where needed,
    and the values kept for parameters the run does not excite.
    """
    check_arrays(data)
    nominal = base_values(base)
    plant = base["plant"]
    area = float(plant["piston_area"])
    supply = float(plant["supply_pressure"])
    stick = float(base["disturbance"]["stick_velocity"])
    mechanics = fit_mechanics(data, area, stick, nominal, two_stage)
    pressure = fit_pressure(data, supply, stick, nominal, two_stage)
    first, second, arx = fit_valve(data, nominal)
    present = np.isfinite(data.x1) & np.isfinite(data.x3) & np.isfinite(data.x4) & np.isfinite(data.u)
    result = Identification({}, duration_s=float(np.count_nonzero(present) * data.period))
    missing = int(present.size - np.count_nonzero(present))
    if missing:
        result.warnings.append(
            f"{missing} of {present.size} ticks incomplete in the bag (missing samples); fitted around them"
        )
    for names, fit in (
        (MECHANICS, mechanics),
        (PRESSURE, pressure),
        (VALVE_FIRST, first),
        (VALVE_SECOND, second),
    ):
        for i, name in enumerate(names):
            result.estimates[name] = Estimate(
                name, float(fit.x[i]), float(fit.ci[i]), nominal[name], UNITS[name]
            )
    scale_force = float(np.sqrt(np.nanmean((area * data.x3) ** 2)))
    scale_dx3 = float(np.sqrt(np.nanmean(np.gradient(data.x3, data.period) ** 2)))
    scale_x4 = float(np.sqrt(np.nanmean(data.x4**2)))
    result.fit = {
        "mechanics_rms_N": mechanics.rms,
        "force_rms_N": scale_force,
        "mechanics_nrmse": mechanics.rms / scale_force if scale_force else math.nan,
        "pressure_rms_Pa_per_s": pressure.rms,
        "pressure_nrmse": pressure.rms / scale_dx3 if scale_dx3 else math.nan,
        "valve_first_order_rms_m": first.rms,
        "valve_second_order_rms_m": second.rms,
        "valve_first_order_nrmse": first.rms / scale_x4 if scale_x4 else math.nan,
        "valve_second_order_nrmse": second.rms / scale_x4 if scale_x4 else math.nan,
        **arx,
    }
    velocity, noise = friction_velocity(data.x2)
    keep = slip_mask(velocity, stick + 2.0 * noise) & complete_rows(data)
    result.fit["velocity_noise_m_per_s"] = noise_level(data.x2)
    result.fit["slip_edge_m_per_s"] = STICK_MARGIN * (stick + 2.0 * noise)
    wrap_phase(result)
    flag_unexcited(result, mechanics, stick)
    flag_fit_quality(result, mechanics, pressure, first, second)
    if data.velocity_derived:
        result.warnings.append("no piston velocity recorded: x2 is the derivative of x1 (7-sample cubic fit)")
    result.curves = {
        "t_mechanics": data.t[1:-1][keep],
        "mechanics_residual_N": mechanics.residual,
        "t": data.t[1:-1][keep],
        "pressure_residual_Pa_per_s": pressure.residual,
        "t_valve": np.concatenate([data.t[p] for p in segments(data)]),
        "x4": np.concatenate([data.x4[p] for p in segments(data)]),
        "x4_first_order": np.concatenate([data.x4[p] for p in segments(data)]) + first.residual,
        "x4_second_order": np.concatenate([data.x4[p] for p in segments(data)]) + second.residual,
    }
    return result
