"""``eh-bag replay``: run the controller core over the recorded sensor and reference streams.

For every recorded tick (distinct command stamp t_k, see
:mod:`eh_bag.align`) the law is stepped with the measurement and reference
the node had: in lockstep mode the piston, pressure, spool and reference
samples stamped exactly t_k (the node's own trigger), in real time the
newest ones stamped at or before t_k. A tick without complete data is a
hold (integrators frozen, safe command), as in the node. The recomputed
commands are compared with the recorded ones: on a lockstep bag replayed
with the recorded controller they agree to :data:`RTOL` / :data:`ATOL`; on
a real-time bag only approximately (a 5 s composed run, 2026-12-15: rms du
6.3e-5 against a mean |u| of 2.1e-3), as the bag does not hold what the
node had at each tick exactly (arrival times, the reference evaluated at
the sample's stamp). Times are printed from the run's start (0 in
lockstep, the first command in real time), as ``eh-bag report`` does.

Replayed with another controller, preset or parameter (``--preset``,
``--set``) it reports how the commands differ on the recorded data, and
predicts how the tracking error would have differed: both laws are run in
closed loop with the simulation plant (``eh_plant_sim``) from the recorded
initial state against the recorded reference, and their tracking metrics
(the ``eh-sim`` definitions) are compared with each other and with the
recorded run's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.align import align, command_ticks, control_period, latest_at, run_mode, stamp_origin
from eh_bag.bagread import FloatArray, RunData, Series, load_run, progress_bar
from eh_bag.metrics import tracking_metrics
from eh_bag.storage import BagError
from eh_msgs_py import topics as contract
from eh_msgs_py.samples import Measurement, ReferenceSample

RTOL = 1e-9
"""Relative tolerance of command agreement (the law is the same code on the same float inputs)."""
ATOL = 1e-12
"""Absolute tolerance of command agreement [-]."""

STAMP_TOLERANCE_S = 1e-7
"""Two stamps closer than this [s] are the same tick (header stamps carry integer nanoseconds)."""

SAFE_COMMAND = 0.0
"""The node's safe command (spool centred) on a tick without complete data."""


@dataclass(frozen=True)
class LawChoice:
    """A controller of the registry: kind, preset (None = default) and dotted-path overrides."""

    kind: str
    preset: str | None
    overrides: Mapping[str, Any]
    design_from: Path | None = None
    """Plant file whose model the law is designed for (None: the preset's model)."""

    def label(self) -> str:
        """``kind/preset`` plus overrides (and the design's plant file), for the terminal."""
        text = f"{self.kind}/{self.preset or 'default'}"
        if self.overrides:
            text += " " + " ".join(f"{k}={v}" for k, v in self.overrides.items())
        if self.design_from is not None:
            text += f" designed for {self.design_from}"
        return text


@dataclass
class CommandComparison:
    """Recomputed against recorded commands."""

    ticks: int
    stepped: int
    held: int
    max_abs_diff: float
    rms_diff: float
    agreeing: int
    first_disagreement_s: float | None

    @property
    def agree(self) -> bool:
        """Every tick within tolerance."""
        return self.ticks > 0 and self.agreeing == self.ticks


@dataclass
class ReplayResult:
    """What ``eh-bag replay`` found."""

    bag: Path
    mode: str
    recorded_law: LawChoice | None
    replayed_law: LawChoice
    comparison: CommandComparison
    u_replayed: FloatArray
    u_recorded: FloatArray
    predicted: dict[str, dict[str, float]] | None = None
    prediction_note: str = ""


def recorded_law(run: RunData) -> LawChoice | None:
    """The controller the node reported on /diagnostics (``controller: kind/preset``), if any."""
    text = run.latest_value("controller")
    if not text or "/" not in text:
        return None
    kind, preset = text.split("/", 1)
    return LawChoice(kind, preset or None, {})


def make_law(choice: LawChoice, sample_time: float) -> Any:
    """The controller core of ``choice`` (imported lazily: scipy synthesis only when replaying)."""
    from eh_controller.core.registry import make_controller  # noqa: PLC0415 - heavy, only when replaying
    from eh_msgs_py.params import ParameterError  # noqa: PLC0415

    try:
        return make_controller(
            choice.kind,
            choice.preset,
            dict(choice.overrides) or None,
            sample_time=sample_time,
            design_from=choice.design_from,
        )
    except (ParameterError, ValueError, KeyError, TypeError) as err:
        raise BagError(f"controller {choice.label()}: {err}") from None


def _inputs(run: RunData, ticks: FloatArray, exact: bool) -> dict[str, np.ndarray]:
    """Per input topic, the index of the sample each tick uses (-1: none)."""
    out: dict[str, np.ndarray] = {}
    for topic in (contract.JOINT_STATES, contract.LOAD_PRESSURE, contract.SPOOL, contract.REFERENCE):
        series = run.series.get(topic.name)
        if series is None or not len(series):
            out[topic.name] = np.full(ticks.size, -1)
            continue
        index = latest_at(series, ticks)
        if exact:
            found = index >= 0
            same = np.zeros(ticks.size, dtype=bool)
            same[found] = np.abs(series.stamp[index[found]] - ticks[found]) < STAMP_TOLERANCE_S
            index = np.where(same, index, -1)
        out[topic.name] = index
    return out


def _value(series: Series, name: str, i: int) -> float:
    return float(series.values[name][i])


def recompute(run: RunData, law: Any, progress: bool = True) -> tuple[FloatArray, int, int]:
    """(commands, stepped ticks, held ticks) of ``law`` over the recorded ticks of ``run``."""
    ticks, _ = command_ticks(run)
    index = _inputs(run, ticks, exact=run_mode(run) == "lockstep")
    piston = run.series.get(contract.JOINT_STATES.name)
    pressure = run.series.get(contract.LOAD_PRESSURE.name)
    spool = run.series.get(contract.SPOOL.name)
    reference = run.series.get(contract.REFERENCE.name)
    u = np.full(ticks.size, SAFE_COMMAND)
    stepped = held = 0
    bar = progress_bar(ticks.size if progress else 0, "replaying")
    for k in range(ticks.size):
        bar.update(1)
        ip = index[contract.JOINT_STATES.name][k]
        iq = index[contract.LOAD_PRESSURE.name][k]
        isp = index[contract.SPOOL.name][k]
        ir = index[contract.REFERENCE.name][k]
        if (
            min(ip, iq, isp, ir) < 0
            or piston is None
            or pressure is None
            or spool is None
            or reference is None
        ):
            law.hold()
            held += 1
            continue
        measurement = Measurement(
            stamp=min(float(piston.stamp[ip]), float(pressure.stamp[iq]), float(spool.stamp[isp])),
            piston_position=_value(piston, "x1", ip),
            piston_velocity=_value(piston, "x2", ip),
            load_pressure=_value(pressure, "x3", iq),
            spool_position=_value(spool, "x4", isp),
        )
        sample = ReferenceSample(
            float(reference.stamp[ir]), *(_value(reference, n, ir) for n in contract.REFERENCE_NAMES)
        )
        out = law.step(measurement, sample)
        stepped += 1
        u[k] = out.u if out.ok and math.isfinite(out.u) else SAFE_COMMAND
    bar.close()
    return u, stepped, held


def compare(
    ticks: FloatArray, replayed: FloatArray, recorded: FloatArray, stepped: int, held: int
) -> CommandComparison:
    """Agreement of two command sequences within :data:`RTOL` / :data:`ATOL`."""
    if not ticks.size:
        return CommandComparison(0, stepped, held, math.nan, math.nan, 0, None)
    diff = replayed - recorded
    ok = np.abs(diff) <= ATOL + RTOL * np.abs(recorded)
    bad = np.flatnonzero(~ok)
    return CommandComparison(
        ticks=int(ticks.size),
        stepped=stepped,
        held=held,
        max_abs_diff=float(np.max(np.abs(diff))),
        rms_diff=float(np.sqrt(np.mean(diff**2))),
        agreeing=int(np.count_nonzero(ok)),
        first_disagreement_s=float(ticks[bad[0]]) if bad.size else None,
    )


class RecordedReference:
    """The recorded reference as a ``sample(t)`` source: the newest sample stamped <= t (+ offset)."""

    def __init__(self, series: Series, offset: float) -> None:
        self._series = series
        self._offset = offset
        self._stamps, self._first = np.unique(series.stamp, return_index=True)

    def sample(self, t: float) -> ReferenceSample:
        """Reference at plant time ``t`` [s]."""
        # Stamps went through integer nanoseconds: allow for that rounding, not for a whole period.
        position = int(np.searchsorted(self._stamps, t + self._offset + STAMP_TOLERANCE_S, side="right")) - 1
        i = int(self._first[max(position, 0)])
        return ReferenceSample(t, *(float(self._series.values[n][i]) for n in contract.REFERENCE_NAMES))


def predict(
    run: RunData,
    laws: Mapping[str, Any],
    t_start: float,
    progress: bool,
    plant_file: Path | None = None,
) -> dict[str, dict[str, float]]:
    """Tracking metrics of each law in closed loop with the simulation plant, from the recorded start.

    ``plant_file``: the plant simulated (None: eh_plant_sim's default, the paper's); with
    ``--design-from`` it is that file, the best model of the rig the bag came from.
    """
    from eh_controller.core.closed_loop import run as closed_loop  # noqa: PLC0415 - only when predicting
    from eh_plant_sim.core.parameters import load_simulation_config  # noqa: PLC0415
    from eh_plant_sim.core.plant import SimulationPlant  # noqa: PLC0415

    trace = align(run)
    reference = run.series[contract.REFERENCE.name]
    first = int(
        np.flatnonzero(np.isfinite(trace["x1"]) & np.isfinite(trace["x3"]) & np.isfinite(trace["x4"]))[0]
    )
    x5 = trace["x5"][first] if math.isfinite(trace["x5"][first]) else 0.0
    start_state = [trace[c][first] for c in ("x1", "x2", "x3", "x4")] + [x5]
    period = control_period(trace["stamp"])
    duration = float(trace["stamp"][-1] - trace["stamp"][first]) + period
    metrics: dict[str, dict[str, float]] = {}
    for name, law in laws.items():
        plant = SimulationPlant(load_simulation_config(plant_file))
        plant.reset(np.asarray(start_state, dtype=float), time=float(trace["t"][first]))
        source = RecordedReference(reference, offset=float(trace["stamp"][first] - trace["t"][first]))
        law.reset()
        simulated = closed_loop(plant, source, law, duration, progress=progress)
        bound = float(getattr(getattr(law, "config", None), "u_max", math.inf))
        metrics[name] = tracking_metrics(
            simulated.t,
            simulated.r,
            simulated.x1,
            simulated.u,
            plant.control_period,
            u_max=bound,
            t_start=t_start,
        )
    return metrics


def replay(
    bag: Path | str,
    kind: str | None = None,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    t_start: float = 2.0,
    progress: bool = True,
    design_from: Path | str | None = None,
) -> ReplayResult:
    """Replay ``bag`` through the controller core; see the module docstring.

    ``design_from``: a plant file (``eh-bag identify --out``); the replayed law is designed for
    its model, and the prediction simulates that plant for both laws.
    """
    plant_file = Path(design_from) if design_from is not None else None
    if plant_file is not None and not plant_file.is_file():
        raise BagError(f"{plant_file}: no such plant file (--design-from)")
    run = load_run(bag, progress=progress)
    ticks, u_recorded = command_ticks(run)
    if not ticks.size:
        raise BagError(
            f"{bag}: no {contract.SERVOVALVE_COMMAND.resolve(run.namespace)} messages, nothing to replay"
        )
    absent = [n for n in run.missing if not n.endswith(contract.DIAGNOSTICS.name)]
    if absent:
        raise BagError(f"{bag}: cannot replay without {', '.join(absent)}")
    recorded = recorded_law(run)
    base = recorded or LawChoice(kind or "bcsm-hinf", None, {})
    chosen_kind = kind or base.kind
    if preset is None and chosen_kind == base.kind:
        preset = base.preset
    choice = LawChoice(chosen_kind, preset, dict(overrides or {}), plant_file)
    period = control_period(ticks)
    law = make_law(choice, period)
    u_replayed, stepped, held = recompute(run, law, progress)
    result = ReplayResult(
        Path(bag),
        run_mode(run),
        recorded,
        choice,
        # Times from the run's start, as the report's (0 in lockstep, the first command in real time).
        compare(ticks - stamp_origin(run, ticks), u_replayed, u_recorded, stepped, held),
        u_replayed,
        u_recorded,
    )
    if recorded is not None and choice != recorded:
        try:
            laws = {"recorded": make_law(recorded, period), "replayed": make_law(choice, period)}
            result.predicted = predict(run, laws, t_start, progress, plant_file)
            trace = align(run)
            valid = np.isfinite(trace["r"]) & np.isfinite(trace["x1"])
            result.predicted["measured"] = tracking_metrics(
                trace["t"][valid],
                trace["r"][valid],
                trace["x1"][valid],
                trace["u"][valid],
                period,
                u_max=float(getattr(getattr(laws["recorded"], "config", None), "u_max", math.inf)),
                t_start=t_start,
            )
        except (ValueError, IndexError, ImportError) as err:
            result.prediction_note = f"no error prediction: {err}"
    elif recorded is None:
        result.prediction_note = (
            "no error prediction: the bag does not say which controller ran (/diagnostics)"
        )
    return result


def _mm(value: float) -> str:
    return f"{value * 1e3:.4f} mm"


def format_replay(result: ReplayResult) -> str:
    """The replay result as text."""
    c = result.comparison
    recorded = result.recorded_law.label() if result.recorded_law else "unknown"
    lines = [
        f"bag: {result.bag}  mode: {result.mode}",
        f"recorded controller: {recorded}; replayed: {result.replayed_law.label()}",
        f"ticks: {c.ticks} ({c.stepped} stepped, {c.held} held for incomplete data)",
        f"commands: max |du| {c.max_abs_diff:.3g}, rms du {c.rms_diff:.3g}, "
        f"{c.agreeing}/{c.ticks} within rtol {RTOL:g} / atol {ATOL:g}",
    ]
    if c.agree:
        lines.append("=> the recomputed commands reproduce the recorded ones")
    else:
        lines.append(f"=> the commands differ (first at t = {c.first_disagreement_s:.4f} s)")
        lines.append(
            f"   mean |u|: recorded {np.mean(np.abs(result.u_recorded)):.4g}, "
            f"replayed {np.mean(np.abs(result.u_replayed)):.4g}; "
            f"peak |u|: recorded {np.max(np.abs(result.u_recorded)):.4g}, "
            f"replayed {np.max(np.abs(result.u_replayed)):.4g}"
        )
    if result.predicted:
        p = result.predicted
        plant = (
            f"plant {result.replayed_law.design_from}"
            if result.replayed_law.design_from
            else "simulation plant"
        )
        lines.append(f"predicted tracking ({plant} from the recorded start, recorded reference):")
        for name in ("measured", "recorded", "replayed"):
            if name in p:
                label = {
                    "measured": "measured in the bag",
                    "recorded": "recorded law, simulated",
                    "replayed": "replayed law, simulated",
                }[name]
                m = p[name]
                lines.append(
                    f"  {label:<26} rms error {_mm(m['rms_error_m'])}, "
                    f"max error {_mm(m['max_error_m'])}, u_peak {m['u_peak']:.4g}"
                )
        if "recorded" in p and "replayed" in p and p["recorded"]["rms_error_m"] > 0:
            change = p["replayed"]["rms_error_m"] / p["recorded"]["rms_error_m"] - 1.0
            lines.append(
                f"  => predicted rms error change with {result.replayed_law.label()}: {change * 100:+.1f} %"
            )
    if result.prediction_note:
        lines.append(result.prediction_note)
    return "\n".join(lines)
