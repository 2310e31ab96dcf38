"""``eh-sim``: the offline closed loop (no ROS) of reference, controller and simulation plant.

Runs the five-state simulation plant of Sec. IV (second-order servovalve)
with a 1 kHz zero-order hold against the configured reference, under a
controller of ``eh_controller`` or an open-loop valve input, and writes a
CSV trace, the tracking metrics as JSON and PNG figures. Deterministic: the
same arguments give the same files.

User errors (a bad YAML file, an out-of-range value, an unknown preset)
print one line ``eh-sim: error: ...`` and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from eh_bag.metrics import tracking_metrics
from eh_bringup.closed_loop import Trace, run
from eh_msgs_py.config import config_file
from eh_msgs_py.params import ParameterError, load_yaml, replace
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config
from eh_plant_sim.sensors import SensorModel, Sensors, load_sensor_model

PROG = "eh-sim"
OPEN_LOOP = "open-loop"
CONTROLLER_CHOICES = (OPEN_LOOP, "bcsm-hinf", "bcsm-ref13", "pid")
REFERENCE_CHOICES = ("chen", "hold", "step", "sine", "multisine", "excitation")
METRICS_START = 2.0
"""Start of the metrics window [s] (after the engagement transient), as in the issue's goals."""

OPEN_LOOP_AMPLITUDES = (2.0e-4, 1.0e-4, 0.5e-4)
"""Open-loop valve input: amplitudes [-] of the multisine components (spool about +-0.3 mm)."""
OPEN_LOOP_FREQUENCIES = (0.5, 1.3, 2.9)
"""Open-loop valve input: frequencies [Hz] of the multisine components."""
OPEN_LOOP_PHASES = (0.0, 1.0, 2.0)
"""Open-loop valve input: phases [rad] of the multisine components."""


def open_loop_input(t: float) -> float:
    """The open-loop servovalve input u(t) = sum A_i sin(2 pi f_i t + phi_i) [-].

    Small (|u| <= 3.5e-4, spool within about +-0.33 mm) and slow (0.5, 1.3,
    2.9 Hz), so that the piston moves a few centimetres about the spring
    equilibrium: a look at the plant, not a tracking run.
    """
    return sum(
        a * math.sin(2.0 * math.pi * f * t + p)
        for a, f, p in zip(OPEN_LOOP_AMPLITUDES, OPEN_LOOP_FREQUENCIES, OPEN_LOOP_PHASES, strict=True)
    )


def _controllers_available() -> bool:
    return importlib.util.find_spec("eh_controller.core.registry") is not None


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface of ``eh-sim``."""
    default_controller = CONTROLLER_CHOICES[1] if _controllers_available() else OPEN_LOOP
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Offline closed loop without ROS: reference (eh_reference), controller (eh_controller) "
            "and the five-state simulation plant (eh_plant_sim, Loukianov et al. 2009 Sec. IV), "
            "1 kHz zero-order hold, deterministic."
        ),
        epilog=(
            "examples:\n"
            "  eh-sim --duration 20 --csv run.csv --json run.json --plot run.png\n"
            "  eh-sim --controller pid --set kp=0.8 --set ki=40 --no-disturbance\n"
            "  eh-sim --controller bcsm-hinf --compare bcsm-ref13 --compare pid --plot compare.png\n"
            "  eh-sim --controller open-loop --reference hold --duration 5 --csv plant.csv\n"
            "  eh-sim --sensors rig --no-velocity-sensor --compare pid\n"
            f"The open-loop input is a small multisine valve command (amplitudes {OPEN_LOOP_AMPLITUDES}, "
            f"frequencies {OPEN_LOOP_FREQUENCIES} Hz).\n"
            f"Metrics (--json and the summary) are taken over t >= {METRICS_START:g} s by default."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--duration", type=float, default=20.0, metavar="S", help="simulated time [s] (default 20)"
    )
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_CHOICES,
        default=default_controller,
        help=f"controller, or '{OPEN_LOOP}' for the open-loop valve input (default {default_controller})",
    )
    parser.add_argument(
        "--preset", default=None, help="controller preset, e.g. tuned or paper (default: the kind's)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override one controller parameter (dotted name for nested sections); repeatable",
    )
    parser.add_argument(
        "--compare",
        action="append",
        default=[],
        choices=CONTROLLER_CHOICES,
        metavar="KIND",
        help="also run this controller (its default preset) on the same plant and reference; repeatable. "
        "--plot then draws the paper-style comparison (Figs. 5-7) and --json adds its metrics",
    )
    parser.add_argument(
        "--reference",
        choices=REFERENCE_CHOICES,
        default=None,
        help="reference profile (default: reference.yaml's)",
    )
    parser.add_argument("--reference-config", type=Path, metavar="YAML", help="reference configuration file")
    parser.add_argument(
        "--plant-config", type=Path, metavar="YAML", help="plant configuration file (plant.yaml)"
    )
    parser.add_argument(
        "--no-disturbance", action="store_true", help="switch off the external load and the friction (w = 0)"
    )
    parser.add_argument(
        "--sensors",
        default="ideal",
        metavar="PRESET",
        help="sensor model: a preset of eh_plant_sim (ideal, rig, poor) or a YAML file of its fields "
        "(default ideal: exact readings); the simulator node's own implementation, seeded",
    )
    parser.add_argument(
        "--no-velocity-sensor",
        action="store_true",
        help="publish no piston velocity (as the simulator's publish_piston_velocity: false): "
        "the controller estimates x2",
    )
    parser.add_argument(
        "--metrics-start",
        type=float,
        default=METRICS_START,
        metavar="S",
        help="start of the metrics window [s]",
    )
    parser.add_argument(
        "--csv", type=Path, metavar="PATH", help="write the trace (t,r,r_d1..r_d4,x1..x5,u) as CSV"
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the tracking metrics as JSON")
    parser.add_argument("--plot", type=Path, metavar="PATH", help="write the figures as PNG")
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    return parser


@dataclass(frozen=True)
class _Run:
    """One configured loop: what to build for a controller kind."""

    kind: str
    preset: str | None
    overrides: dict[str, Any]


class UserError(Exception):
    """A mistake in the command line or a configuration file: reported in one line."""


def _parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    overrides: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise UserError(f"--set {item!r}: expected NAME=VALUE")
        try:
            overrides[name.strip()] = yaml.safe_load(text)
        except yaml.YAMLError:
            raise UserError(f"--set {item!r}: cannot read the value {text!r}") from None
    return overrides


def _simulation_config(args: argparse.Namespace) -> SimulationConfig:
    config = load_simulation_config(args.plant_config)
    if args.no_disturbance:
        config = replace(
            config, disturbance=replace(config.disturbance, load_enabled=False, friction_enabled=False)
        )
    return config


def _reference_config(args: argparse.Namespace) -> Any:
    from eh_reference.core import ReferenceConfig  # noqa: PLC0415 - the reference core compiles with numba

    path = args.reference_config or config_file("eh_reference", "reference.yaml")
    config = load_yaml(ReferenceConfig, path)
    return config if args.reference is None else replace(config, kind=args.reference)


def _make_input(spec: _Run, sample_time: float) -> tuple[Any, float]:
    """The controller (or open-loop input) of ``spec`` and its input bound u_max [-]."""
    if spec.kind == OPEN_LOOP:
        if spec.preset is not None or spec.overrides:
            raise UserError("--preset and --set apply to a controller, not to the open-loop input")
        return open_loop_input, math.inf
    if not _controllers_available():
        raise UserError(
            f"controller {spec.kind!r} is not available yet (eh_controller.core.registry is missing)"
        )
    from eh_controller.core.registry import make_controller  # noqa: PLC0415 - scipy synthesis only when needed

    try:
        controller = make_controller(spec.kind, spec.preset, spec.overrides or None, sample_time=sample_time)
    except (ValueError, KeyError, TypeError) as err:
        raise UserError(f"{spec.kind}: {err}") from None
    bound = getattr(getattr(controller, "config", None), "u_max", math.inf)
    return controller, float(bound)


def sensor_overrides(kind: str, model: SensorModel, overrides: dict[str, Any]) -> dict[str, Any]:
    """``overrides`` plus the pressure noise the sensors give a bcsm law (unless set explicitly).

    The law lowers its pressure-error estimate's bandwidth for it (docs/controller.md, sensors);
    on the rig the same figure is the driver's FluidPressure.variance.
    """
    if (
        not kind.startswith("bcsm")
        or "law.pressure_noise" in overrides
        or model.load_pressure_variance == 0.0
    ):
        return overrides
    return {**overrides, "law.pressure_noise": math.sqrt(model.load_pressure_variance)}


def _simulate(
    spec: _Run,
    plant_config: SimulationConfig,
    reference_config: Any,
    duration: float,
    progress: bool,
    sensors: SensorModel,
    piston_velocity: bool,
) -> tuple[Trace, float, float]:
    """Run one loop; return the trace, its input bound and the wall time [s]."""
    from eh_plant_sim.core.plant import SimulationPlant  # noqa: PLC0415 - numba only once arguments are valid
    from eh_reference.core import make_reference  # noqa: PLC0415

    plant = SimulationPlant(plant_config)
    reference = make_reference(reference_config, start_position=float(plant.state[0]), start_time=plant.time)
    if spec.kind != OPEN_LOOP:
        spec = _Run(spec.kind, spec.preset, sensor_overrides(spec.kind, sensors, spec.overrides))
    drive, bound = _make_input(spec, plant.control_period)
    begin = time.perf_counter()
    trace = run(
        plant,
        reference,
        drive,
        duration,
        progress=progress,
        sensors=None if sensors == SensorModel() else Sensors(sensors),
        piston_velocity=piston_velocity,
    )
    return trace, bound, time.perf_counter() - begin


def _metrics(trace: Trace, bound: float, t_start: float) -> dict[str, float]:
    return tracking_metrics(
        trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=bound, t_start=t_start
    )


def _summary(kind: str, metrics: dict[str, float], duration: float, wall: float) -> str:
    return (
        f"{kind}: rms error {metrics['rms_error_m'] * 1e3:.3f} mm, "
        f"max error {metrics['max_error_m'] * 1e3:.3f} mm, "
        f"u_peak {metrics['u_peak']:.3g}, saturated {metrics['saturated_fraction'] * 100:.1f} %, "
        f"control variation {metrics['control_variation']:.3g} 1/s; "
        f"{duration:g} s simulated in {wall:.2f} s ({duration / wall:.0f}x real time)"
    )


def _write(path: Path, writer: Callable[[Path], object]) -> None:
    try:
        writer(path)
    except OSError as err:
        raise UserError(f"{path}: cannot write ({err.strerror})") from None


def _main(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.duration) and args.duration > 0.0):
        raise UserError(f"--duration: {args.duration!r} must be a positive number of seconds")
    if args.metrics_start >= args.duration and args.json is not None:
        raise UserError(f"--metrics-start {args.metrics_start:g} s is not before the end of the run")
    main_run = _Run(args.controller, args.preset, _parse_overrides(args.overrides))
    runs = [main_run] + [_Run(kind, None, {}) for kind in args.compare if kind != args.controller]
    plant_config = _simulation_config(args)
    reference_config = _reference_config(args)
    sensors = load_sensor_model(args.sensors)
    traces: dict[str, Trace] = {}
    metrics: dict[str, dict[str, float]] = {}
    for spec in runs:
        trace, bound, wall = _simulate(
            spec,
            plant_config,
            reference_config,
            args.duration,
            not args.quiet,
            sensors,
            not args.no_velocity_sensor,
        )
        traces[spec.kind] = trace
        if args.metrics_start < args.duration:
            metrics[spec.kind] = _metrics(trace, bound, args.metrics_start)
            if not args.quiet:
                print(_summary(spec.kind, metrics[spec.kind], args.duration, wall))
    main_trace = traces[main_run.kind]
    if args.csv is not None:
        _write(args.csv, main_trace.to_csv)
    if args.json is not None:
        document = {
            "controller": main_run.kind,
            "preset": main_run.preset,
            "overrides": main_run.overrides,
            "reference": reference_config.kind,
            "disturbance": not args.no_disturbance,
            "sensors": args.sensors,
            "piston_velocity_sensor": not args.no_velocity_sensor,
            "duration_s": args.duration,
            "control_period_s": main_trace.control_period,
            "metrics": metrics[main_run.kind],
            "compare": {kind: values for kind, values in metrics.items() if kind != main_run.kind},
        }
        _write(
            args.json, lambda path: path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
        )
    if args.plot is not None:
        from eh_bringup.figures import plot_comparison, plot_trace  # noqa: PLC0415 - matplotlib only when plotting

        title = f"{main_run.kind}, reference {reference_config.kind}, " + (
            "no disturbance" if args.no_disturbance else "paper disturbance"
        )
        if len(traces) > 1:
            _write(args.plot, lambda path: plot_comparison(traces, path, title))
        else:
            _write(args.plot, lambda path: plot_trace(main_trace, path, title))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``eh-sim``; returns the exit status (0, or 2 for a user error)."""
    args = build_parser().parse_args(argv)
    try:
        _main(args)
    except (UserError, ParameterError, FileNotFoundError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
