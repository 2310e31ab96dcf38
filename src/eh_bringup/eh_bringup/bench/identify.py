"""Plant identification (issue 16): time to identify a 20 s bag, accuracy per parameter, and the
tracking of the design for the identified model against the paper's design on the changed plant.

``python -m eh_bringup.bench.identify [--duration S] [--sensors PRESET ...]``

The plant is the paper's with the issue's changes (mass +15 %, alpha -20 %,
gamma +10 %, friction x1.5). For each recording (the Chen tracking run and
the excitation profile, each with the sensor presets given) the offline
loop with the nominal bcsm-hinf design is run, its readings are written to
a bag as the recorder writes them, and ``eh-bag identify`` (read + fit) is
timed on that bag. Then:

- accuracy: the relative error of every estimate, its 95 % half-width
  relative to the value, and whether it was flagged as not excited;
- least squares against two-stage least squares (the mechanics and pressure
  fits), and the valve's equation error (ARX) against its output error;
- tracking: 20 s Chen run on the changed plant (noise-free sensors) by the
  bcsm-hinf design for the paper's model, for each identified plant file,
  and for the true changed model (the best a design can get from its model).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from eh_bag.identify import RunArrays, identify_arrays, identify_bag, load_base, write_plant_yaml
from eh_bag.identify.synthetic import CHANGES, FRICTION_SCALE, changed_config, offline_run, truth
from eh_bag.metrics import tracking_metrics
from eh_bag.storage import BagWriter, TopicInfo, message_definition
from eh_controller.core.closed_loop import run
from eh_controller.core.registry import make_controller
from eh_msgs_py import topics as contract
from eh_msgs_py.config import config_file
from eh_msgs_py.params import load_yaml, replace, save_yaml
from eh_plant_sim.core import SimulationPlant
from eh_plant_sim.core.parameters import SimulationConfig
from eh_reference.core import ReferenceConfig, make_reference

NAMES = (
    "m",
    "ks",
    "bd",
    "alpha",
    "beta",
    "gamma",
    "an",
    "bn",
    "cn",
    "load_offset",
    "load_amplitude",
    "load_frequency",
    "static_friction",
    "coulomb_friction",
    "stribeck_velocity",
)
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _reference(kind: str) -> Any:
    config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    return make_reference(replace(config, kind=kind), 0.0, 0.0)


def _stamp(ns: int) -> Any:
    t = TYPESTORE.types
    return t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
    )


def _joint(ns: int, name: str, position: list[float], velocity: list[float], effort: list[float]) -> bytes:
    msg = TYPESTORE.types["sensor_msgs/msg/JointState"](
        header=_stamp(ns),
        name=[name],
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64),
    )
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def write_bag(path: Path, data: RunArrays) -> None:
    """``data`` as the recorder writes a lockstep run (every topic stamped t_k)."""
    writer = BagWriter(path)
    topics = (contract.JOINT_STATES, contract.LOAD_PRESSURE, contract.SPOOL, contract.SERVOVALVE_COMMAND)
    index = {
        topic: writer.add_topic(
            TopicInfo(topic.resolve(), topic.type_name, (), message_definition(topic.type_name)[1])
        )
        for topic in topics
    }
    pressure_type = TYPESTORE.types["sensor_msgs/msg/FluidPressure"]
    for k in range(data.t.size):
        ns = round(float(data.t[k]) * 1e9)
        pressure = pressure_type(header=_stamp(ns), fluid_pressure=float(data.x3[k]), variance=0.0)
        messages = {
            contract.JOINT_STATES: _joint(ns, contract.PISTON_JOINT, [data.x1[k]], [data.x2[k]], []),
            contract.LOAD_PRESSURE: bytes(TYPESTORE.serialize_cdr(pressure, "sensor_msgs/msg/FluidPressure")),
            contract.SPOOL: _joint(ns, contract.SPOOL_JOINT, [data.x4[k]], [], []),
            contract.SERVOVALVE_COMMAND: _joint(ns, contract.SERVOVALVE_JOINT, [], [], [data.u[k]]),
        }
        for topic, channel in index.items():
            writer.write(channel, 1_700_000_000 * 10**9 + ns, messages[topic])
    writer.close()


def tracking(config: SimulationConfig, design_from: Path | None, duration: float) -> dict[str, float]:
    """20 s Chen run of bcsm-hinf on ``config``, designed for ``design_from`` (None: the paper's model)."""
    controller = make_controller("bcsm-hinf", design_from=design_from)
    trace = run(SimulationPlant(config), _reference("chen"), controller, duration, progress=False)
    u_max = float(getattr(getattr(controller, "config", None), "u_max", np.inf))
    return tracking_metrics(
        trace.t, trace.r, trace.x1, trace.u, trace.control_period, u_max=u_max, t_start=2.0
    )


def main(argv: list[str] | None = None) -> int:
    """Print the tables."""
    parser = argparse.ArgumentParser(prog="python -m eh_bringup.bench.identify", description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0, help="length of each recording [s]")
    parser.add_argument("--sensors", nargs="+", default=["ideal", "rig"], help="sensor presets")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_identify_") as folder:
        _run(args, Path(folder))
    return 0


def _run(args: argparse.Namespace, work: Path) -> None:
    config = changed_config()
    expected = truth(config)
    base = load_base(None)
    plants: dict[str, Path] = {}
    print(
        f"changed plant: mass x{CHANGES['mass']}, alpha x{CHANGES['alpha']}, gamma x{CHANGES['gamma']}, "
        f"friction x{FRICTION_SCALE}; nominal bcsm-hinf design recording {args.duration:g} s"
    )
    print(f"\n{'recording':<22} {'read + fit':>10} {'fit':>7}  warnings")
    results = {}
    for kind in ("chen", "excitation"):
        for sensors in args.sensors:
            label = f"{kind}/{sensors}"
            data = offline_run(config, kind, sensors, args.duration)
            bag = work / label.replace("/", "_")
            write_bag(bag, data)
            begin = time.perf_counter()
            result = identify_bag(bag, progress=False, check=False)
            total = time.perf_counter() - begin
            begin = time.perf_counter()
            identify_arrays(data, base)
            fit_s = time.perf_counter() - begin
            plants[label] = work / f"{bag.name}.yaml"
            write_plant_yaml(result, base, plants[label], str(bag))
            results[label] = (result, data)
            flagged = [n for n, e in result.estimates.items() if not e.trusted]
            print(f"{label:<22} {total:>9.2f}s {fit_s:>6.2f}s  not resolved: {', '.join(flagged) or '-'}")

    print(
        "\naccuracy: relative error of the estimate (95 % half-width relative to the value; * not resolved)"
    )
    labels = list(results)
    print(f"{'parameter':<18}" + "".join(f"{label:>22}" for label in labels))
    for name in NAMES:
        cells = []
        for label in labels:
            e = results[label][0].estimates[name]
            mark = "*" if not e.excited else " "
            cells.append(
                f"{(e.value / expected[name] - 1) * 100:+8.2f} % ({e.relative_ci * 100:6.2g} %){mark}"
            )
        print(f"{name:<18}" + "".join(f"{c:>22}" for c in cells))
    for label in labels:
        fit = results[label][0].fit
        print(
            f"  {label}: Ka {results[label][0].estimates['Ka'].value:.4f}, tau "
            f"{results[label][0].estimates['tau'].value * 1e3:.3f} ms (first-order fit of eq. 7); valve ARX "
            f"(equation error) an {(fit['an_arx'] / expected['an'] - 1) * 100:+.2f} %, output error "
            f"{(results[label][0].estimates['an'].value / expected['an'] - 1) * 100:+.2f} %"
        )

    print("\nplain least squares against two-stage least squares (relative error of m, alpha, gamma, Fc)")
    for label in labels:
        data = results[label][1]
        plain = identify_arrays(data, base, two_stage=False)
        two = results[label][0]
        cells = []
        for name in ("m", "alpha", "gamma", "coulomb_friction"):
            cells.append(
                f"{name} {(plain.estimates[name].value / expected[name] - 1) * 100:+.2f} / "
                f"{(two.estimates[name].value / expected[name] - 1) * 100:+.2f} %"
            )
        print(f"  {label:<20} " + "; ".join(cells))

    truth_file = work / "true_changed_plant.yaml"
    save_yaml(config, truth_file)
    print(
        f"\ntracking on the changed plant, 20 s Chen, metrics over t >= 2 s ({args.duration:g} s recordings)"
    )
    print(f"{'design model':<34} {'RMS error':>10} {'max error':>10} {'u_peak':>8}")
    rows: list[tuple[str, Path | None]] = [("paper's (nominal)", None)]
    rows += [(f"identified from {label}", path) for label, path in plants.items()]
    rows.append(("true changed plant", truth_file))
    nominal_rms = 0.0
    for name, path in rows:
        metrics = tracking(config, path, 20.0)
        rms = metrics["rms_error_m"]
        nominal_rms = nominal_rms or rms
        print(
            f"{name:<34} {rms * 1e3:>7.4f} mm {metrics['max_error_m'] * 1e3:>7.4f} mm "
            f"{metrics['u_peak']:>8.4g}  ({(rms / nominal_rms - 1) * 100:+.1f} %)"
        )


if __name__ == "__main__":
    raise SystemExit(main())
