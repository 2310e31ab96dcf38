"""Which estimates to trust: not excited, not separable, on a bound of their fit, from a fit that describes
its data poorly; and the design model's Ka, tau from the second-order valve when the first-order one is not
trusted."""

from __future__ import annotations

import math
from dataclasses import replace

from eh_bag.identify.lsq import Fit
from eh_bag.identify.mechanics import MECHANICS
from eh_bag.identify.pressure import PRESSURE
from eh_bag.identify.types import UNITS, Estimate, Identification
from eh_bag.identify.valve import VALVE_FIRST, VALVE_SECOND

LOAD_FLOOR = 1e-3
"""A load sine below this share of the RMS of La x3 (or below 3x its interval) is not seen: without
noise the intervals only measure the model's discretisation error, and a spurious line of a few
tenths of a newton comes out 'significant' (measured 0.26 N +- 2e-6 N with no load sine at all)."""
HUMP_SEEN = 0.05
"""Static friction and Stribeck velocity are 'not resolved' when the hump (Fs - Fc) exp(-(|x2| - vb)
/ vs) has decayed below this share where the kept (slip) data begin."""
EXCITED_RELATIVE_CI = 0.5
"""A parameter whose 95 % interval half-width exceeds this share of its value is 'not excited'."""
SEPARATION_CORRELATION = 0.995
"""|correlation| of two estimates above which the run cannot separate them."""
POOR_FIT_NRMSE_OUTPUT_ERROR = 0.4
"""A valve fit (output error on x4) whose residual RMS exceeds this share of the spool's RMS fits its
data poorly. Measured (10 s offline runs, Chen and excitation, ideal and 'rig' sensors, the paper's,
the changed, a heavier, a lighter and a slow-valve rig; docs/identification.md): first order 0.012-0.2
where it describes the valve, 0.75-0.82 on the heavier rig (a chattering command the first-order model
passes and the valve's second order filters); second order at most 0.04."""
POOR_FIT_NRMSE_EQUATION_ERROR = 0.9
"""The same for the equation-error fits (mechanics, pressure), whose residual holds the differentiated
sensor noise: measured at most 0.09 (mechanics) and 0.54 (pressure, 'rig' sensors) on the same runs;
above 0.9 the model explains less than a fifth of the target's variance."""


def wrap_phase(result: Identification) -> None:
    phase = result.estimates["load_phase"]
    wrapped = (phase.value + math.pi) % (2 * math.pi) - math.pi
    result.estimates["load_phase"] = Estimate(
        phase.name,
        wrapped,
        phase.ci,
        phase.base,
        phase.unit,
        note="not in the plant file (M(t) has no phase)",
    )


SECOND_ORDER_SOURCE = "second-order valve fit, eq. (6)"
FIT_PARTS = (
    ("mechanics fit, eq. (2)", MECHANICS, "mechanics_nrmse", POOR_FIT_NRMSE_EQUATION_ERROR),
    ("pressure fit, eq. (5)", PRESSURE, "pressure_nrmse", POOR_FIT_NRMSE_EQUATION_ERROR),
    ("first-order valve fit, eq. (7)", VALVE_FIRST, "valve_first_order_nrmse", POOR_FIT_NRMSE_OUTPUT_ERROR),
    (SECOND_ORDER_SOURCE, VALVE_SECOND, "valve_second_order_nrmse", POOR_FIT_NRMSE_OUTPUT_ERROR),
)
"""(label, parameters, fit statistic, poor-fit threshold) of the four fits."""


def flag_fit_quality(result: Identification, *fits: Fit) -> None:
    """Name each estimate that ended on a bound of its fit or comes from a fit that describes its data
    poorly, and hand the design model's Ka, tau the second-order valve's when that one is trusted.

    The first-order valve (7) of the design model is a fit to the recorded spool; when the command
    carries content the valve's second order filters (a chattering command, measured on a rig of 3x
    the mass: nrmse 0.75), the first-order fit stretches tau to filter it (10 ms against 1.7 ms) and a
    design for it is far worse than the nominal one. The second-order fit (6) then still describes the
    valve; the first-order model with its DC gain and its mean delay (the first moment of the impulse
    response, -G'(0)/G(0)) is Ka = cn/an, tau = bn/an.
    """
    for (label, names, statistic, threshold), fit in zip(FIT_PARTS, fits, strict=True):
        nrmse = result.fit[statistic]
        poor = not (math.isfinite(nrmse) and nrmse <= threshold)
        result.fit_quality[statistic.removesuffix("_nrmse")] = "poor" if poor else "good"
        if poor:
            result.warnings.append(
                f"{label} describes its data poorly: nrmse {nrmse:.3g} (above {threshold:g}); "
                f"{', '.join(names)} are not used as estimated"
            )
        for i, name in enumerate(names):
            on_bound = bool(fit.at_bound[i]) and name != "load_phase"  # the phase is periodic
            if on_bound:
                result.warnings.append(
                    f"{name} ended on a bound of its fit: {fit.x[i]:.4g} {UNITS[name]}; not used as estimated"
                )
            if on_bound or poor:
                result.estimates[name] = replace(result.estimates[name], on_bound=on_bound, poor_fit=poor)
    e = result.estimates
    if all(e[name].trusted for name in VALVE_FIRST):
        return
    if all(e[name].trusted for name in VALVE_SECOND):
        an, bn, cn = (e[name].value for name in VALVE_SECOND)
        derived = {"Ka": cn / an, "tau": bn / an}
        for name in VALVE_FIRST:
            e[name] = replace(e[name], derived=derived[name], derived_from=SECOND_ORDER_SOURCE)
        result.warnings.append(
            f"Ka, tau written from the second-order valve fit: Ka = cn/an = {derived['Ka']:.4g}, "
            f"tau = bn/an = {derived['tau']:.4g} s (the first-order model with its DC gain and mean delay)"
        )
    else:
        for name in VALVE_FIRST:  # one model: a trusted Ka does not go with the base tau
            e[name] = replace(e[name], derived=e[name].base, derived_from="base value")
        result.warnings.append(
            "Ka, tau kept at the base values: neither valve fit is trusted "
            f"(base Ka {e['Ka'].base:.4g}, tau {e['tau'].base:.4g} s)"
        )


def flag_unexcited(result: Identification, mechanics: Fit, stick_velocity: float) -> None:
    for name, estimate in list(result.estimates.items()):
        if name == "load_phase":
            continue
        if not (math.isfinite(estimate.ci) and estimate.relative_ci <= EXCITED_RELATIVE_CI):
            result.estimates[name] = Estimate(
                name,
                estimate.value,
                estimate.ci,
                estimate.base,
                estimate.unit,
                excited=False,
                note="not excited by this run; the plant file keeps the base value",
            )
            result.warnings.append(
                f"{name} not excited by this run: {estimate.value:.4g} +- {estimate.ci:.3g} {estimate.unit} "
                f"(interval wider than {EXCITED_RELATIVE_CI * 100:.0f} % of the value); kept at the base "
                f"value {estimate.base:.4g}"
            )
    body = ("m", "ks", "bd")
    for i in range(3):
        for j in range(i + 1, 3):
            rho = mechanics.correlation[i, j]
            if math.isfinite(rho) and abs(rho) > SEPARATION_CORRELATION:
                result.warnings.append(
                    f"the run cannot separate {body[i]} and {body[j]} (estimates correlated {rho:+.4f}); "
                    "excite more frequencies (eh_reference kind 'excitation')"
                )
    # Inside the left-out band the Stribeck hump is not seen; when it has decayed to a few percent
    # at the edge of the kept data, Fs and vs trade off (a large Fs with a small vs fits alike).
    vs = result.estimates["stribeck_velocity"].value
    seen = math.exp(-max(result.fit.get("slip_edge_m_per_s", 0.0) - stick_velocity, 0.0) / vs)
    if seen < HUMP_SEEN and result.estimates["static_friction"].excited:
        for name in ("static_friction", "stribeck_velocity"):
            e = result.estimates[name]
            result.estimates[name] = Estimate(
                name,
                e.value,
                e.ci,
                e.base,
                e.unit,
                excited=False,
                note=f"not resolved: {'the plant file keeps the base value'}",
            )
            result.warnings.append(
                f"{name} not resolved by this run: {e.value:.4g} {e.unit}, but the Stribeck hump has "
                f"decayed to {seen * 100:.1f} % where the kept data begin (|x2| > "
                f"{result.fit['slip_edge_m_per_s']:.3g} m/s, widened for the velocity noise); kept at the "
                f"base value {e.base:.4g}"
            )
    amplitude = result.estimates["load_amplitude"]
    floor = max(3.0 * amplitude.ci, LOAD_FLOOR * result.fit["force_rms_N"])
    if amplitude.excited and amplitude.value < floor:
        result.estimates["load_amplitude"] = Estimate(
            amplitude.name, amplitude.value, amplitude.ci, amplitude.base, amplitude.unit, excited=False
        )
        result.warnings.append(
            f"load_amplitude not resolved: {amplitude.value:.3g} N is below {floor:.3g} N (3x its interval, "
            f"or {LOAD_FLOOR:g} of the RMS of La x3); kept at the base value {amplitude.base:.4g} N"
        )
    if not result.estimates["load_amplitude"].excited and result.estimates["load_frequency"].excited:
        e = result.estimates["load_frequency"]
        result.estimates["load_frequency"] = Estimate(
            e.name, e.value, e.ci, e.base, e.unit, excited=False, note="no load sine to time"
        )
        result.warnings.append(
            f"load_frequency not resolved: the load's sine is not seen (amplitude not excited); kept at "
            f"the base value {e.base:.4g} rad/s"
        )
    if result.estimates["load_amplitude"].excited and not result.estimates["load_frequency"].excited:
        result.warnings.append("load_frequency not resolved: the run is shorter than a few load periods")
