"""The result for the terminal (a table) and as a JSON-ready mapping."""

from __future__ import annotations

import math
from typing import Any

from eh_bag.identify.types import PLANT_FIELDS, Identification


def format_identification(result: Identification) -> str:
    """The estimates, intervals, base values, the values written, fit quality and warnings as text."""
    lines = [
        f"identified from {result.duration_s:.1f} s:",
        f"  {'parameter':<18} {'estimate':>12}  {'95 % CI':>10}  {'base':>10}  {'written':>12}  unit",
    ]
    for e in result.estimates.values():
        mark = "" if e.trusted else "  " + ", ".join(e.flags).upper()
        if e.derived is not None:
            mark += f"  (written from the {e.derived_from})"
        written = e.written if e.name in PLANT_FIELDS else math.nan
        lines.append(
            f"  {e.name:<18} {e.value:>12.5g}  {e.ci:>10.3g}  {e.base:>10.5g}  {written:>12.5g}  "
            f"{e.unit}{mark}"
        )
    fit = result.fit
    lines.append(
        f"fit: mechanics nrmse {fit['mechanics_nrmse']:.3g}, pressure nrmse {fit['pressure_nrmse']:.3g}, "
        f"valve nrmse {fit['valve_first_order_nrmse']:.3g} (first order) / "
        f"{fit['valve_second_order_nrmse']:.3g} (second order)"
    )
    lines.append("fits: " + ", ".join(f"{part} {quality}" for part, quality in result.fit_quality.items()))
    lines += [f"warning: {w}" for w in result.warnings]
    if result.design_check is not None:
        lines += result.design_check.lines()
    return "\n".join(lines)


def identification_document(result: Identification) -> dict[str, Any]:
    """The result as a JSON-ready mapping (estimates, warnings, fit statistics)."""
    return {
        "duration_s": result.duration_s,
        "estimates": {
            e.name: {
                "value": e.value,
                "ci95": e.ci,
                "base": e.base,
                "unit": e.unit,
                "excited": e.excited,
                "on_bound": e.on_bound,
                "poor_fit": e.poor_fit,
                "trusted": e.trusted,
                **({"written": e.written, "source": e.source} if e.name in PLANT_FIELDS else {}),
                **({"note": e.note} if e.note else {}),
            }
            for e in result.estimates.values()
        },
        "warnings": list(result.warnings),
        "fit": dict(result.fit),
        "fit_quality": dict(result.fit_quality),
        **({"design_check": result.design_check.document()} if result.design_check is not None else {}),
    }
