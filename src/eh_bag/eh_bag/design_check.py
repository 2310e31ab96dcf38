"""Check the design for an identified plant before ``eh-bag identify`` recommends it.

A design model (8) is only as good as the fits behind it, and a model that is right can still give a
worse law than the paper's (measured on a rig of 0.7x the mass: the design for its true model tracks
it at 1.0 mm RMS, the nominal design at 0.032 mm). So the nominal design and the design for the
identified plant are both run, in closed loop, on the identified plant (the five-state simulation
plant of Sec. IV with the identified parameters: second-order valve (6), friction (46), load), against
the default reference (``eh_reference/config/reference.yaml``: the Chen reference the controller node
tracks), with the offline loop of ``eh-sim`` and ``eh-bag replay``
(:func:`eh_controller.core.closed_loop.run`) and the tracking metrics of :mod:`eh_bag.metrics`.

The design is recommended only when it is predicted at least as good as the nominal one: its RMS
error no higher, and its control variation not above both the nominal's and :data:`CHATTER_LIMIT`.
A design that cannot be made (the Riccati synthesis (17)/(26) fails for the identified model) or
whose run does not stay finite is not recommended either; the reason is said.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

CHECK_DURATION_S = 10.0
"""Simulated time of each predicted run [s] (metrics over t >= :data:`METRICS_START`)."""
METRICS_START = 2.0
"""Start of the metrics window [s], after the engagement blend, as in ``eh-sim``."""
CHATTER_LIMIT = 0.5
"""Control variation [1/s] above which a law chatters (the limit of the presets' tuning,
``eh_bringup.bench.controller.CHATTER_LIMIT``: a mean step of 5e-4 per period)."""
DEFAULT_KIND = "bcsm-hinf"


@dataclass(frozen=True)
class DesignCheck:
    """The predicted figures of the nominal and the identified design, and the verdict."""

    kind: str
    preset: str | None
    duration_s: float
    nominal: dict[str, float]
    identified: dict[str, float] | None
    recommended: bool
    reason: str

    def label(self) -> str:
        """``kind/preset`` of the law checked."""
        return f"{self.kind}/{self.preset or 'default'}"

    def lines(self) -> list[str]:
        """The check as text lines (the terminal and the plant file's header)."""
        out = [
            f"design check ({self.label()}, {self.duration_s:g} s of the default reference on the "
            f"identified plant, metrics over t >= {METRICS_START:g} s):"
        ]
        for name, metrics in (("nominal design", self.nominal), ("identified design", self.identified)):
            if metrics is not None:
                out.append(f"  {name:<18} {_figures(metrics)}")
        verdict = "design from this plant file" if self.recommended else "keep the nominal design"
        out.append(f"recommendation: {verdict}: {self.reason}")
        return out

    def document(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {
            "controller": self.label(),
            "duration_s": self.duration_s,
            "nominal": dict(self.nominal),
            "identified": None if self.identified is None else dict(self.identified),
            "recommended": self.recommended,
            "reason": self.reason,
        }


def _figures(metrics: Mapping[str, float]) -> str:
    return (
        f"rms error {metrics['rms_error_m'] * 1e3:.4f} mm, max error {metrics['max_error_m'] * 1e3:.3f} mm, "
        f"control variation {metrics['control_variation']:.3g} 1/s, u_peak {metrics['u_peak']:.4g}"
    )


def predict(
    plant_config: Any,
    kind: str = DEFAULT_KIND,
    preset: str | None = None,
    design_from: Path | None = None,
    duration: float = CHECK_DURATION_S,
) -> dict[str, float]:
    """Tracking metrics of the law (designed for ``design_from``, None: the preset's model) on the
    simulation plant ``plant_config`` (a SimulationConfig); ParameterError when the design fails."""
    from eh_bag.metrics import tracking_metrics  # noqa: PLC0415
    from eh_controller.core.closed_loop import run  # noqa: PLC0415
    from eh_controller.core.registry import make_controller  # noqa: PLC0415
    from eh_msgs_py.config import config_file  # noqa: PLC0415
    from eh_msgs_py.params import load_yaml  # noqa: PLC0415
    from eh_plant_sim.core.plant import SimulationPlant  # noqa: PLC0415
    from eh_reference.core import ReferenceConfig, make_reference  # noqa: PLC0415

    controller = make_controller(
        kind, preset, sample_time=plant_config.control_period, design_from=design_from
    )
    plant = SimulationPlant(plant_config)
    reference_config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    reference = make_reference(reference_config, start_position=float(plant.state[0]), start_time=plant.time)
    with np.errstate(all="ignore"):  # a diverging run is judged by its metrics, not by warnings
        trace = run(plant, reference, controller, duration, progress=False)
    u_max = float(getattr(getattr(controller, "config", None), "u_max", math.inf))
    return tracking_metrics(
        trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=u_max, t_start=METRICS_START
    )


def _finite(metrics: Mapping[str, float]) -> bool:
    return all(math.isfinite(metrics[k]) for k in ("rms_error_m", "max_error_m", "control_variation"))


def check_design(
    plant_document: Mapping[str, Any],
    kind: str = DEFAULT_KIND,
    preset: str | None = None,
    duration: float = CHECK_DURATION_S,
) -> DesignCheck:
    """Run the nominal design and the design for ``plant_document`` (a plant.yaml mapping) on that
    plant and decide whether the latter is recommended (see the module docstring)."""
    from eh_controller.core.registry import DEFAULT_PRESETS  # noqa: PLC0415
    from eh_msgs_py.params import ParameterError, from_mapping  # noqa: PLC0415
    from eh_plant_sim.core.parameters import SimulationConfig  # noqa: PLC0415

    config = from_mapping(SimulationConfig, dict(plant_document))
    preset = preset or DEFAULT_PRESETS.get(kind)

    def verdict(identified: dict[str, float] | None, recommended: bool, reason: str) -> DesignCheck:
        return DesignCheck(kind, preset, duration, nominal, identified, recommended, reason)

    nominal = predict(config, kind, preset, None, duration)
    with tempfile.TemporaryDirectory(prefix="eh-bag-design-") as folder:
        plant_file = Path(folder) / "identified.yaml"
        plant_file.write_text(yaml.safe_dump(dict(plant_document), sort_keys=False), encoding="utf-8")
        try:
            identified = predict(config, kind, preset, plant_file, duration)
        except (ParameterError, ValueError, FloatingPointError) as err:
            reason = " ".join(str(err).split())
            return verdict(None, False, f"the design for the identified plant cannot be made ({reason})")
    if not _finite(identified):
        return verdict(identified, False, "the identified design's predicted run does not stay finite")
    if not _finite(nominal):
        return verdict(identified, True, "the nominal design's predicted run does not stay finite")
    rms_id, rms_nom = identified["rms_error_m"], nominal["rms_error_m"]
    cv_id, cv_nom = identified["control_variation"], nominal["control_variation"]
    change = (rms_id / rms_nom - 1.0) * 100.0 if rms_nom > 0.0 else 0.0
    if rms_id > rms_nom:
        return verdict(
            identified,
            False,
            f"the identified design is predicted worse: rms error {rms_id * 1e3:.4f} mm against "
            f"{rms_nom * 1e3:.4f} mm ({change:+.1f} %)",
        )
    if cv_id > max(cv_nom, CHATTER_LIMIT):
        return verdict(
            identified,
            False,
            f"the identified design is predicted to chatter: control variation {cv_id:.3g} 1/s against "
            f"{cv_nom:.3g} 1/s (limit {CHATTER_LIMIT:g} 1/s), though its rms error changes {change:+.1f} %",
        )
    return verdict(
        identified,
        True,
        f"predicted rms error {rms_id * 1e3:.4f} mm against {rms_nom * 1e3:.4f} mm ({change:+.1f} %), "
        f"control variation {cv_id:.3g} 1/s against {cv_nom:.3g} 1/s",
    )
