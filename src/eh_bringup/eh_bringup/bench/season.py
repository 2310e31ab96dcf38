"""A season of bags (issue 31): memory and speed of the streaming reader, the cluster's speed-up, a
fleet's cost on paper, and the change detection on a simulated season.

``python -m eh_bringup.bench season [--quick]``

The bags are synthesized: the offline closed loop (bcsm-hinf on the simulation plant, the 'rig'
sensors) written with the project's own bag writer (:class:`eh_bag.storage.BagWriter`) in the
recorder's lockstep layout (every control topic stamped t_k, /diagnostics with the controller's status
once a second, the recorder's custom data), since recording 10 minutes through the nodes would take
longer than the benchmark. Figures:

- memory: peak RSS of ``eh-bag report --no-files`` (today's, whole run in memory, and the
  streaming one) and of one season task (:func:`eh_bag.season.analyse_bag`) on a 1 min and a 10 min
  bag, each in a fresh process (goal: 10 min within 1.3x of 1 min);
- speed: recorded seconds analysed per CPU second (per core) by today's report, the streaming report
  and one season task, on the same bag in the same run (goal: the streaming report >= 3x today's);
- scale: 20 bags by ``eh-bag season``'s cluster of 1 and of 2 local workers (127.0.0.1);
- the fleet of 50 machines x 8 h x 100 days on paper, from the season task's speed;
- detection: a rig whose health parameters drift 5 % per run (gamma falling: valve wear), one
  with a 50 % step (Coulomb friction: seals; leakage beta is not resolved by 8 s tracking runs,
  measured with --quick), one unchanged, 20 runs each, a load that differs run to run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.fleet import fleet_data
from eh_bag.storage import BagWriter, TopicInfo, WriterOptions, message_definition
from eh_msgs_py import cdr
from eh_msgs_py import topics as contract
from eh_msgs_py.params import replace
from eh_plant_sim.core.parameters import SimulationConfig, load_simulation_config

EPOCH_NS = 1_800_000_000 * 10**9
"""Receive times of the synthesized bags start here (2027-01-15)."""


def _joint(ns: int, name: str | tuple[str, ...], position: Any, velocity: Any, effort: Any) -> bytes:
    names = (name,) if isinstance(name, str) else name
    header = cdr.HeaderView(cdr.StampView(ns // 10**9, ns % 10**9), "")
    return cdr.encode_joint_state(
        cdr.JointStateView(header, names, tuple(position), tuple(velocity), tuple(effort))
    )


def _pressure(ns: int, value: float) -> bytes:
    header = cdr.HeaderView(cdr.StampView(ns // 10**9, ns % 10**9), "")
    return cdr.encode_fluid_pressure(cdr.FluidPressureView(header, float(value), 0.0))


def _diagnostics(ns: int, tick: int) -> bytes:
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    from eh_msgs_py import diagnostics as diag  # noqa: PLC0415

    types = get_typestore(Stores.ROS2_JAZZY)
    t = types.types
    values = {
        diag.KEY_MODE: "lockstep",
        "controller": "bcsm-hinf",
        "u_max": "0.01",
        diag.KEY_TICKS_TOTAL: str(tick),
        diag.KEY_MISSED_TOTAL: "0",
    }
    status = t["diagnostic_msgs/msg/DiagnosticStatus"](
        level=bytes([0])[0],
        name=diag.CONTROLLER_STATUS,
        message="ok",
        hardware_id="",
        values=[t["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values.items()],
    )
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
    )
    msg = t["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status])
    return bytes(types.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


def simulate(config: SimulationConfig, duration: float, seed: int = 0, sensors: str = "rig") -> Any:
    """The offline closed loop on ``config``: (trace, readings (n x 4))."""
    from eh_controller.core.closed_loop import run  # noqa: PLC0415
    from eh_controller.core.registry import make_controller  # noqa: PLC0415
    from eh_msgs_py.config import config_file  # noqa: PLC0415
    from eh_msgs_py.params import load_yaml  # noqa: PLC0415
    from eh_plant_sim.core import SimulationPlant  # noqa: PLC0415
    from eh_plant_sim.sensors import Sensors, load_sensor_model  # noqa: PLC0415
    from eh_reference.core import ReferenceConfig, make_reference  # noqa: PLC0415

    model = (
        replace(load_sensor_model(sensors), seed=seed) if sensors != "ideal" else load_sensor_model(sensors)
    )
    reader = Sensors(model)
    rows: list[tuple[float, float, float, float]] = []

    class _Keep:
        def read(
            self, period: int, x1: float, x2: float, x3: float, x4: float
        ) -> tuple[float, float, float, float]:
            out = reader.read(period, x1, x2, x3, x4)
            if period == len(rows):
                rows.append(out)
            return out

    reference = make_reference(
        load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml")), 0.0, 0.0
    )
    trace = run(SimulationPlant(config), reference, make_controller("bcsm-hinf"), duration, False, _Keep())
    return trace, np.asarray(rows)


def synth_bag(
    path: Path,
    config: SimulationConfig,
    duration: float,
    *,
    rig_id: str = "sim-rig",
    start_ns: int = EPOCH_NS,
    seed: int = 0,
    sensors: str = "rig",
    repeat: int = 1,
) -> Path:
    """A lockstep bag of ``duration`` [s] of the offline loop on ``config``, as the recorder writes it;
    ``repeat`` > 1 writes the run that many times one after the other (a long bag quickly)."""
    trace, readings = simulate(config, duration, seed, sensors)
    custom = {**fleet_data(rig_id, "/eh", now_ns=start_ns), "recorder": "eh_bringup.bench.season"}
    writer = BagWriter(path, WriterOptions(custom_data=custom))
    topics = (
        contract.JOINT_STATES,
        contract.LOAD_PRESSURE,
        contract.SPOOL,
        contract.SERVOVALVE_COMMAND,
        contract.REFERENCE,
        contract.DIAGNOSTICS,
    )
    index = {
        topic: writer.add_topic(
            TopicInfo(topic.resolve(), topic.type_name, (), message_definition(topic.type_name)[1])
        )
        for topic in topics
    }
    n = min(trace.t.size, readings.shape[0])
    span = round(n * float(trace.control_period) * 1e9)
    for tick in range(repeat * n):
        k = tick % n
        ns = (tick // n) * span + round(float(trace.t[k]) * 1e9)
        log = start_ns + ns
        x1, x2, x3, x4 = readings[k]
        reference = (trace.r[k], trace.r_d1[k], trace.r_d2[k], trace.r_d3[k], trace.r_d4[k])
        writer.write(index[contract.REFERENCE], log, _joint(ns, contract.REFERENCE_NAMES, reference, (), ()))
        writer.write(index[contract.JOINT_STATES], log, _joint(ns, contract.PISTON_JOINT, (x1,), (x2,), ()))
        writer.write(index[contract.LOAD_PRESSURE], log, _pressure(ns, x3))
        writer.write(index[contract.SPOOL], log, _joint(ns, contract.SPOOL_JOINT, (x4,), (), ()))
        writer.write(
            index[contract.SERVOVALVE_COMMAND],
            log + 1000,
            _joint(ns, contract.SERVOVALVE_JOINT, (), (), (trace.u[k],)),
        )
        if k % 1000 == 0:
            writer.write(index[contract.DIAGNOSTICS], log + 2000, _diagnostics(ns, tick))
        if k % 500 == 0:
            writer.tick()
    writer.close()
    return path


def _peak_rss_mb(code: str) -> tuple[float, float]:
    """(peak RSS [MB], CPU [s]) of a fresh interpreter running ``code``."""
    script = (
        "import resource, time\n"
        f"{code}\n"
        "u = resource.getrusage(resource.RUSAGE_SELF)\n"
        "print(u.ru_maxrss / 1024.0, u.ru_utime + u.ru_stime)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    rss, cpu = out.split()[-2:]
    return float(rss), float(cpu)


TODAY = "from eh_bag.report import make_report_batch; make_report_batch({bag!r}, None, progress=False)"
STREAM = "from eh_bag.report import make_report; make_report({bag!r}, None, progress=False)"
TASK = "from eh_bag.season import analyse_bag; analyse_bag({bag!r})"
IMPORTS = "import eh_bag.report, eh_bag.season, eh_bag.identify, eh_bag.stream, scipy.optimize, scipy.signal"


def _cost(kind: str, bag: Path) -> tuple[float, float]:
    """(peak RSS [MB], CPU [s] of the analysis alone: the imports measured apart and taken off)."""
    code = {"today": TODAY, "stream": STREAM, "task": TASK}[kind].format(bag=str(bag))
    rss, cpu = _peak_rss_mb(
        f"{IMPORTS}\nc0 = time.process_time()\n{code}\nprint('cpu', time.process_time() - c0)"
    )
    del cpu
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import time\n{IMPORTS}\nc0 = time.process_time()\n{code}\nprint(time.process_time() - c0)",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return rss, float(out.split()[-1])


def bench_memory_speed(work: Path, short_s: float, long_s: float) -> dict[str, Any]:
    config = load_simulation_config()
    began = time.perf_counter()
    short = synth_bag(work / "short", config, short_s, seed=1)
    long = synth_bag(work / "long", config, short_s, seed=2, repeat=round(long_s / short_s))
    print(
        f"synthesized a {short_s:g} s bag and a {long_s:g} s one ({short_s:g} s simulated, written "
        f"{round(long_s / short_s)} times one after the other) in {time.perf_counter() - began:.1f} s wall"
    )
    results: dict[str, Any] = {}
    print(
        f"{'analysis':<34} {f'RSS {short_s:g}s':>10} {f'RSS {long_s:g}s':>10} {'ratio':>6} "
        f"{'rec s / CPU s':>14}"
    )
    for kind, label in (
        ("today", "eh-bag report, today (batch)"),
        ("stream", "eh-bag report, streaming"),
        ("task", "season task (report + identify)"),
    ):
        rss_short, _ = _cost(kind, short)
        rss_long, cpu_long = _cost(kind, long)
        speed = long_s / cpu_long
        results[kind] = {"rss_short_mb": rss_short, "rss_long_mb": rss_long, "speed": speed}
        print(
            f"{label:<34} {rss_short:>8.0f}MB {rss_long:>8.0f}MB {rss_long / rss_short:>6.2f} {speed:>14.1f}"
        )
    print(
        f"streaming report against today's: {results['stream']['speed'] / results['today']['speed']:.2f}x "
        "the "
        f"recorded seconds per CPU second (goal >= 3); memory {long_s:g} s / {short_s:g} s: "
        f"{results['stream']['rss_long_mb'] / results['stream']['rss_short_mb']:.2f} (report), "
        f"{results['task']['rss_long_mb'] / results['task']['rss_short_mb']:.2f} (task) (goal <= 1.3)"
    )
    return results


def _warm(path: str) -> float:
    """A worker's first task: import what a season task imports (so that no round pays for it)."""
    import eh_bag.identify  # noqa: PLC0415
    import eh_bag.season  # noqa: PLC0415
    import eh_bag.stream  # noqa: F401, PLC0415

    return time.perf_counter()


def bench_scale(work: Path, folder: Path, duration: float, rounds: int = 2) -> dict[str, float]:
    """``eh-bag season`` of the bags in ``folder`` on a local cluster of 1 and of 2 workers.

    Each cluster (127.0.0.1, one thread a worker, as ``eh-bag season`` starts its own) is started and
    its workers warmed (the imports) before the clock starts; the season then runs on it through
    ``--scheduler``'s path (:func:`eh_bag.season.run_season` with the scheduler's address), so the
    figure is the analysis of the bags, the detection and the report, without the cluster's start-up
    and shutdown (printed apart). The rounds alternate 1 and 2 workers, so a change of the machine's
    load shows in both."""
    from distributed import Client, LocalCluster  # noqa: PLC0415

    from eh_bag.season import read_runs, run_season  # noqa: PLC0415

    bags = len(list(folder.iterdir()))
    walls: dict[int, list[float]] = {1: [], 2: []}
    tasks: dict[int, list[float]] = {1: [], 2: []}
    startup: dict[int, list[float]] = {1: [], 2: []}
    for round_ in range(rounds):
        for workers in (1, 2):
            out = work / f"season{workers}-{round_}"
            began = time.perf_counter()
            with (
                LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                ) as cluster,
                Client(cluster) as client,
            ):
                client.wait_for_workers(workers)
                client.gather(
                    [
                        client.submit(_warm, str(i), pure=False, workers=[w])
                        for i, w in enumerate(client.scheduler_info()["workers"])
                    ]
                )
                startup[workers].append(time.perf_counter() - began)
                began = time.perf_counter()
                with open(os.devnull, "w") as sink:
                    run_season([folder], out, scheduler=cluster.scheduler_address, log=sink)
                walls[workers].append(time.perf_counter() - began)
            tasks[workers].append(
                sum(float(r.get("analysis_s") or 0.0) for r in read_runs(out / "runs.parquet"))
            )
    one, two = min(walls[1]), min(walls[2])
    load = os.getloadavg()
    print(
        f"scale: {bags} bags of {duration:g} s, eh-bag season on a local cluster (127.0.0.1, 1 thread a "
        f"worker), rounds alternating (cluster started and warmed outside the clock: "
        f"{', '.join(f'{w:.1f}' for w in startup[1] + startup[2])} s)"
    )
    for workers in (1, 2):
        print(
            f"  {workers} worker{'s' if workers > 1 else ' '}: "
            f"{', '.join(f'{w:.1f}' for w in walls[workers])} s wall "
            f"(the tasks' own times summed: {', '.join(f'{t:.1f}' for t in tasks[workers])} s)"
        )
    print(
        f"  speed-up 2 workers against 1: {one / two:.2f}x (best of each; median "
        f"{float(np.median(walls[1])) / float(np.median(walls[2])):.2f}x); nproc {os.cpu_count()}, "
        f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} at the end"
    )
    return {"one": one, "two": two}


def fleet_estimate(task_speed: float) -> None:
    hours = 50 * 8 * 100
    core_hours = hours / task_speed
    print(
        f"fleet on paper: 50 machines x 8 h x 100 days = {hours:,} h of bags; at {task_speed:.0f} recorded "
        "s per "
        f"core second (one season task) that is {core_hours:,.0f} core-hours: {core_hours / 64:,.1f} h on a "
        f"64-core cluster, {core_hours / 2 / 24:,.1f} days on this 2-core machine; per day of the fleet "
        f"({50 * 8} h) {50 * 8 / task_speed:.1f} core-hours"
    )


def _season_plants(runs: int, rng: np.random.Generator) -> dict[str, list[SimulationConfig]]:
    base = load_simulation_config()
    out: dict[str, list[SimulationConfig]] = {"drift": [], "step": [], "steady": []}
    onset_drift, onset_step = runs // 2, runs // 2 + 2
    for i in range(runs):
        d = base.disturbance
        load = replace(
            d,
            load_offset=d.load_offset * float(rng.uniform(0.7, 1.3)),
            load_amplitude=d.load_amplitude * float(rng.uniform(0.7, 1.3)),
            load_frequency=d.load_frequency * float(rng.uniform(0.8, 1.2)),
        )
        drift = 1.0 - 0.05 * max(0, i - onset_drift + 1)
        plant = replace(base.plant, gamma=base.plant.gamma * drift)
        out["drift"].append(replace(base, plant=plant, disturbance=load))
        step = 1.5 if i >= onset_step else 1.0
        out["step"].append(
            replace(base, disturbance=replace(load, coulomb_friction=load.coulomb_friction * step))
        )
        out["steady"].append(replace(base, disturbance=load))
    return out


def bench_detection(work: Path, runs: int, duration: float) -> Path:
    from eh_bag.season import run_season  # noqa: PLC0415

    rng = np.random.default_rng(31)
    plants = _season_plants(runs, rng)
    folder = work / "detection"
    for rig, configs in plants.items():
        for i, config in enumerate(configs):
            synth_bag(
                folder / rig / f"{rig}-{i:02d}",
                config,
                duration,
                rig_id=rig,
                seed=100 + i,
                start_ns=EPOCH_NS + i * 86_400 * 10**9,
            )
    with open(os.devnull, "w") as sink:
        result = run_season([folder], work / "detection-out", log=sink)
    print(
        f"simulated season: 3 rigs x {runs} runs of {duration:g} s, rig sensors, load offset/amplitude "
        "+-30 %, frequency +-20 % per run"
    )
    print(
        f"  drift rig: gamma -5 % per run from run {runs // 2}; step rig: coulomb_friction +50 % from run "
        f"{runs // 2 + 2}; "
        "steady rig: unchanged (runs counted from 0, baseline: the first 5)"
    )
    for alarm in result["alarms"]:
        print(
            f"  alarm {alarm['rig_id']:<7} {alarm['parameter']:<18} {alarm['kind']:<5} change "
            f"{alarm['change']:+.3f} onset {Path(alarm['first_bag']).name} at run {alarm['alarm_bag_index']}"
        )
    if not result["alarms"]:
        print("  no alarm")
    return folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench season", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--quick", action="store_true", help="shorter bags and seasons (20 s / 200 s bags, 12 runs a rig)"
    )
    parser.add_argument(
        "--only",
        choices=("memory", "season"),
        default=None,
        help="only memory/speed/fleet, or only the seasons",
    )
    args = parser.parse_args(argv)
    short_s, long_s = (20.0, 200.0) if args.quick else (60.0, 600.0)
    with tempfile.TemporaryDirectory(prefix="eh-season-bench-") as tmp:
        work = Path(tmp)
        if args.only in (None, "memory"):
            results = bench_memory_speed(work, short_s, long_s)
            fleet_estimate(results["task"]["speed"])
        if args.only in (None, "season"):
            detection = bench_detection(work, 12 if args.quick else 20, 8.0)
            bench_scale(work, detection / "steady", 8.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
