"""Process faults (issue 11): SIGKILL each process of the real-time loop, N times, and time the survivors.

    python -m eh_bringup.bench faults                          # 30 kills per role, profile and no profile
    python -m eh_bringup.bench.faults --kills 5 --roles simulator,controller
    python -m eh_bringup.bench.faults --profile                # only the shipped DDS profile
    python -m eh_bringup.bench.faults --stack-on-stall         # gdb stacks of a survivor that stalls

For each role (simulator, controller, reference, recorder) the loop runs as
separate processes (recorder, controller, reference, simulator, as
``eh-bringup run --layout processes`` starts them, real-time preset); the role's
process is SIGKILLed under the running loop, then restarted and the loop
waited for to track again, N times. Each configuration (``profile``: the
project's Fast DDS profile, user data over UDP; ``no-profile``: rmw's
default under LOCALHOST, user data over shared memory, the configuration
before the fix) runs in a worker process of its own, since Fast DDS reads
the profile once per process. Printed per role and configuration, worst and
p99 over the kills (not asserted):

- ``safe``: simulator killed: time from the SIGKILL to the first safe
  command (u = 0) the probe receives, by the time its DDS layer received it
  (rmw's ``received_timestamp``; goal: ``stale_timeout_s`` + 2 periods);
- ``react``: the same, by the controller's own /diagnostics
  (``fault_since_steady_s``: the tick that published it); ``sample``: its
  newest sample's arrival, relative to the kill (data still in flight);
- ``centre``: controller killed: from the SIGKILL to the simulator's
  centring of the valve, the steady time it reports on /diagnostics
  (``last_centred_steady_s``; goal: ``command_timeout_s`` + 10 ms);
- ``ctrl tick`` / ``sim tick``: tick delay of the survivors in the 1 s after
  the kill, from their own /diagnostics windows: the controller's
  ``jitter_max_s``, the simulator's ``tick_gap_max_s`` minus one period
  (goal: 5 ms);
- ``rec gap``: longest gap of each surviving 1 kHz topic in the recorder's
  bag over the 1 s after the kill; after a recorder kill, whether the
  restarted recorder's bag holds every topic.

With ``--stack-on-stall`` a survivor that has not reacted 200 ms after its
deadline is dumped with ``gdb -batch -ex 'thread apply all bt'`` (files in
the run folder). The figures end with the CPU cost of the profile: three
1 kHz topics between two processes, both configurations alternating
(``--cpu-rounds``, ``--cpu-seconds``), CPU of the pair in % of one core.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eh_bringup.bringup import (
    CONTROLLER,
    RECORDER,
    REFERENCE,
    SIMULATOR,
    RunOptions,
    build_params,
    process_set,
)
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.runtime.environment import DDS_PROFILE_VARIABLES, dds_profile_env, lease_domain, local_ros_env

ROLES = {"simulator": SIMULATOR, "controller": CONTROLLER, "reference": REFERENCE, "recorder": RECORDER}
LAYOUTS = ("processes", "driver")
"""processes: every node its own process (before the composition work); driver: the harvester's
layout, reference + controller in the container and the simulator as a stand-in driver beside it."""
CONFIGS = ("no-profile", "profile")
SETTLE_S = 1.0
"""Tracking time before each kill [s]."""
OBSERVE_S = 1.0
"""Window after each kill over which the survivors' tick delay and the bag's gaps are taken [s]."""
RECOVER_TIMEOUT_S = 60.0
STALL_MARGIN_S = 0.2
"""A survivor later than its deadline by this much is dumped with --stack-on-stall [s]."""
# The 1 kHz topics each role publishes (what the recorder cannot record while it is dead).
PUBLISHED = {
    "simulator": (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL),
    "controller": (topics.SERVOVALVE_COMMAND,),
    "reference": (topics.REFERENCE,),
    "recorder": (),
}
FAST_TOPICS = (
    topics.JOINT_STATES,
    topics.LOAD_PRESSURE,
    topics.SPOOL,
    topics.SERVOVALVE_COMMAND,
    topics.REFERENCE,
)
OUT_DIR = Path("out") / "bench" / "faults"


@dataclass
class KillRecord:
    """What one kill gave; NaN where the figure does not apply to the role."""

    wall_ns: int
    safe_s: float = float("nan")
    react_s: float = float("nan")
    sample_s: float = float("nan")
    centre_s: float = float("nan")
    controller_tick_s: float = float("nan")
    simulator_tick_s: float = float("nan")
    controller_tick_before_s: float = float("nan")
    simulator_tick_before_s: float = float("nan")
    recorder_gap_s: float = float("nan")
    recorder_gap_before_s: float = float("nan")
    recovered: bool = False
    stacks: list[str] = field(default_factory=list)


class _Probe:
    """An rclpy node on its own context: commands and /diagnostics statuses with receive times."""

    def __init__(self, domain_id: int) -> None:
        import rclpy  # noqa: PLC0415 - rclpy only in the worker, after the environment is set
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415
        from rclpy.context import Context  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
        from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415
        from sensor_msgs.msg import JointState  # noqa: PLC0415

        from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS  # noqa: PLC0415

        self._wall_minus_steady = time.time() - time.monotonic()
        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("eh_faults_probe", context=self._context)
        self.lock = threading.Lock()
        self.commands: list[tuple[float, float]] = []
        self.statuses: list[tuple[float, diag.StatusReport]] = []
        self.node.create_subscription(  # rclpy passes the message info to a two-argument callback
            JointState,
            topics.SERVOVALVE_COMMAND.resolve(),
            self._on_command,  # type: ignore[arg-type]
            CONTROL_QOS,
        )
        self.node.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diag, DIAGNOSTICS_QOS
        )
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            self._executor.spin_once(timeout_sec=0.01)

    def _on_command(self, msg: Any, info: Any) -> None:
        # When the probe's DDS layer received it (rmw's received_timestamp, system clock), moved to the
        # steady clock: the probe's own executor delay (this Python callback) is not the survivor's.
        received = info["received_timestamp"] * 1e-9 - self._wall_minus_steady
        with self.lock:
            self.commands.append((received, float(msg.effort[0]) if msg.effort else float("nan")))

    def _on_diag(self, msg: Any) -> None:
        now = time.monotonic()
        with self.lock:
            self.statuses += [(now, s) for s in diag.parse_diagnostics(msg)]

    def first_safe_after(self, t0: float) -> float | None:
        with self.lock:
            commands = list(self.commands)
        return safe_onset(commands, t0)

    def statuses_between(self, name: str, t0: float, t1: float) -> list[diag.StatusReport]:
        with self.lock:
            return [s for t, s in self.statuses if t0 <= t <= t1 and s.name == name]

    def tracking_since(self, t0: float) -> bool:
        ok = self.statuses_between(diag.CONTROLLER_STATUS, t0, float("inf"))
        with self.lock:
            moving = any(t >= t0 and u != 0.0 for t, u in self.commands)
        return bool(ok) and ok[-1].level == diag.OK and moving

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown()
        self.node.destroy_node()
        self._context.try_shutdown()


def safe_onset(commands: Sequence[tuple[float, float]], killed: float, hold: float = 0.2) -> float | None:
    """Receive time [s] of the first command after ``killed`` that starts ``hold`` [s] of safe commands.

    ``commands``: (receive time, u) in arrival order. A single tick on the safe command before the
    watchdog's reaction (a loaded machine gives some) does not count; None until ``hold`` has passed.
    """
    after = [(t, u) for t, u in commands if t >= killed]
    for i, (t, u) in enumerate(after):
        if u == 0.0 and after[-1][0] >= t + hold and all(v == 0.0 for s, v in after[i:] if s <= t + hold):
            return t
    return None


def centring_latency(received: Sequence[tuple[float, diag.StatusReport]], killed: float) -> float | None:
    """Time [s] from ``killed`` until the simulator reports the valve centred, None while it does not.

    ``received``: (receive time, simulator status) pairs. The valve is centred when the last centring
    (``last_centred_steady_s``) is later than the last command (``last_command_steady_s``); when that
    centring came before the kill (a gap in the commands just before it) the latency is 0.
    """
    for t, status in received:
        at, command = status.number(diag.KEY_LAST_CENTRED), status.number(diag.KEY_LAST_COMMAND)
        if t >= killed and at is not None and command is not None and at >= command:
            return max(0.0, at - killed)
    return None


def _wait(predicate: Any, timeout: float, poll: float = 0.002) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(poll)
    return bool(predicate())


def _dump_stacks(pid: int, path: Path) -> str:
    """gdb stacks of every thread of ``pid`` into ``path``; the path (or why not)."""
    try:
        out = subprocess.run(
            ["gdb", "-batch", "-p", str(pid), "-ex", "thread apply all bt 30"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        ).stdout
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"gdb failed: {err}"
    path.write_text(out, encoding="utf-8")
    return str(path)


def _bag_gaps(bag: Path, kills: Sequence[KillRecord], silenced: Sequence[str]) -> None:
    """Longest gap [s] of each surviving 1 kHz topic in ``bag`` over each kill's observation window;
    ``silenced``: the roles whose topics die with the killed process (the container hosts two)."""
    from eh_bag.bagread import open_bag  # noqa: PLC0415

    dead = {t.resolve() for role in silenced for t in PUBLISHED[role]}
    surviving = {t.resolve() for t in FAST_TOPICS} - dead
    times: dict[str, list[int]] = {name: [] for name in surviving}
    with open_bag(bag) as reader:
        connections = [c for c in reader.connections if c.topic in surviving]
        for connection, stamp, _ in reader.messages(connections=connections):
            times[connection.topic].append(stamp)
    arrays = {name: np.asarray(sorted(t), dtype=np.int64) for name, t in times.items()}

    def longest_gap(t0: int, t1: int) -> float:
        gaps = []
        for stamps in arrays.values():
            inside = stamps[(stamps >= t0) & (stamps <= t1)]
            # No message at all in the window counts as the whole window.
            gaps.append(float(np.max(np.diff(inside))) * 1e-9 if inside.size > 1 else OBSERVE_S)
        return max(gaps) if gaps else float("nan")

    window = round(OBSERVE_S * 1e9)
    for kill in kills:
        kill.recorder_gap_s = longest_gap(kill.wall_ns - 10_000_000, kill.wall_ns + window)
        kill.recorder_gap_before_s = longest_gap(kill.wall_ns - window, kill.wall_ns)


def run_worker(
    role: str, kills: int, config: str, stack_on_stall: bool, run_dir: Path, layout: str = "processes"
) -> dict[str, Any]:
    """Kill ``role``'s process ``kills`` times under the running loop (``layout`` as ``eh-bringup
    --layout``); the records and the run's timeouts."""
    run_dir.mkdir(parents=True, exist_ok=True)
    if config == "profile":
        # The probe's participant too: a profiled writer still opens an unprofiled reader's SHM port.
        dds_profile_env(os.environ)
    with lease_domain() as lease:
        env = local_ros_env(lease.domain_id, force=True)
        if config == "no-profile":
            for name in DDS_PROFILE_VARIABLES:
                env.pop(name, None)
        bag_dir = run_dir / "bag"
        # Either layout as `eh-bringup run --mode realtime --layout LAYOUT` starts it (the preset's
        # SCHED_FIFO where permitted).
        options = RunOptions(mode="realtime", record=True, layout=layout)
        params = build_params(options, run_dir, bag_dir)
        launches = process_set(record=True, layout=layout, mode="realtime")
        process_of = {node.name: launch for launch in launches for node in launch.nodes}
        target = process_of[ROLES[role].name]
        stale = float(params[CONTROLLER.name].get("stale_timeout_s", 0.01))
        command_timeout = float(params[SIMULATOR.name].get("command_timeout_s", 0.1))
        path = write_params_file(run_dir / "params.yaml", params)
        records: list[KillRecord] = []
        bags = [bag_dir]
        probe = _Probe(lease.domain_id)
        try:
            with ProcessGroup(env, run_dir / "logs") as group:
                for launch in launches:
                    group.start(launch.name, ros_argv(launch.executable, [path], args=launch.args))
                if not _wait(lambda: probe.tracking_since(time.monotonic() - 0.5), RECOVER_TIMEOUT_S, 0.05):
                    raise RuntimeError(f"{role}/{config}: the loop never tracked; logs in {run_dir}")
                survivors = {
                    "simulator": process_of[CONTROLLER.name].name,
                    "controller": process_of[SIMULATOR.name].name,
                }
                for k in range(kills):
                    time.sleep(SETTLE_S)
                    record = _kill_once(
                        group,
                        probe,
                        (role, target.name, survivors.get(role, "")),
                        k,
                        (stale, command_timeout),
                        stack_on_stall,
                        run_dir,
                    )
                    records.append(record)
                    node_path = path
                    if role == "recorder":
                        bags.append(run_dir / f"bag_{k + 1}")
                        params[RECORDER.name]["output"] = str(bags[-1])
                        node_path = write_params_file(run_dir / f"params_{k + 1}.yaml", params)
                    restarted = time.monotonic()
                    group.start(target.name, ros_argv(target.executable, [node_path], args=target.args))
                    record.recovered = _wait(
                        lambda since=restarted: (
                            probe.tracking_since(since)
                            and (role != "recorder" or "recording" in group[RECORDER.name].log_text())
                        ),
                        RECOVER_TIMEOUT_S,
                        0.05,
                    )
                    if not record.recovered:
                        print(f"  {role}/{config}: kill {k + 1}: no recovery in {RECOVER_TIMEOUT_S:g} s")
                        break
                # The last restarted recorder records a few seconds, enough to show every topic in its bag.
                time.sleep(3.0 if role == "recorder" else OBSERVE_S)
        finally:
            probe.close()
        recorded: dict[str, int] = {}
        if role != "recorder":
            role_of = {node.name: name for name, node in ROLES.items()}
            _bag_gaps(bag_dir, records, [role_of[node.name] for node in target.nodes])
        else:
            from eh_bag.bagread import open_bag  # noqa: PLC0415

            with open_bag(bags[-1]) as reader:
                recorded = {c.topic: c.msgcount for c in reader.connections}
    return {
        "role": role,
        "config": config,
        "layout": layout,
        "process": target.name,
        "stale_timeout_s": stale,
        "command_timeout_s": command_timeout,
        "records": [asdict(r) for r in records],
        "last_bag_counts": recorded,
    }


def _kill_once(
    group: ProcessGroup,
    probe: _Probe,
    who: tuple[str, str, str],
    k: int,
    timeouts: tuple[float, float],
    stack_on_stall: bool,
    run_dir: Path,
) -> KillRecord:
    """``who``: the role, its process and the surviving process whose reaction is timed;
    ``timeouts``: the controller's ``stale_timeout_s`` and the simulator's ``command_timeout_s``."""
    role, victim, survivor = who
    stale, command_timeout = timeouts
    killed_wall = time.time_ns()
    killed = time.monotonic()
    group[victim].kill()
    record = KillRecord(wall_ns=killed_wall)

    def centred() -> float | None:
        with probe.lock:
            received = [(t, s) for t, s in probe.statuses if s.name == diag.PLANT_STATUS and t >= killed]
        latency = centring_latency(received, killed)
        return None if latency is None else killed + latency

    def any_safe() -> float | None:
        with probe.lock:
            return next((t for t, u in probe.commands if t >= killed and u == 0.0), None)

    if role in ("simulator", "controller"):
        if role == "simulator":
            deadline, seen = stale, lambda: probe.first_safe_after(killed)
            # The stack is taken when not even one safe command came (the onset needs 0.2 s more).
            reacted = any_safe
        else:
            deadline, seen = command_timeout, centred
            reacted = centred
        if not _wait(lambda: reacted() is not None, deadline + STALL_MARGIN_S) and stack_on_stall:
            dump = _dump_stacks(group[survivor].pid, run_dir / f"stall_{role}_{k + 1}_{survivor}.txt")
            record.stacks.append(dump)
            print(
                f"  kill {k + 1} of the {role}: no reaction after {deadline + STALL_MARGIN_S:.2f} s: {dump}"
            )
        _wait(lambda: seen() is not None, 5.0)
        at = seen()
        if at is not None:
            if role == "simulator":
                record.safe_s = at - killed
                record.react_s, record.sample_s = _controller_reaction(probe, killed)
            else:
                record.centre_s = at - killed
    time.sleep(max(0.0, killed + OBSERVE_S + 0.15 - time.monotonic()))
    end = killed + OBSERVE_S + 0.15
    if role != "controller":
        record.controller_tick_s = _controller_tick(probe, killed, end)
        record.controller_tick_before_s = _controller_tick(probe, killed - OBSERVE_S, killed)
    if role != "simulator":
        record.simulator_tick_s = _simulator_tick(probe, killed, end)
        record.simulator_tick_before_s = _simulator_tick(probe, killed - OBSERVE_S, killed)
    return record


def _controller_reaction(probe: _Probe, killed: float) -> tuple[float, float]:
    """From the controller's own /diagnostics after ``killed``: when it published the fault's first safe
    command and when its newest sample had arrived, each relative to the kill [s] (NaN: not reported)."""
    for status in probe.statuses_between(diag.CONTROLLER_STATUS, killed, float("inf")):
        since, sample = status.number(diag.KEY_FAULT_SINCE), status.number(diag.KEY_LAST_SAMPLE)
        if since is not None and since >= killed:
            return since - killed, (sample - killed) if sample is not None else float("nan")
    return float("nan"), float("nan")


def _controller_tick(probe: _Probe, t0: float, t1: float) -> float:
    """Largest ``jitter_max_s`` of the controller's /diagnostics windows received in [t0, t1] [s]."""
    windows = probe.statuses_between(diag.CONTROLLER_STATUS, t0, t1)
    return max((j for s in windows if (j := s.number(diag.KEY_JITTER_MAX)) is not None), default=float("nan"))


def _simulator_tick(probe: _Probe, t0: float, t1: float) -> float:
    """Largest ``tick_gap_max_s`` of the simulator's windows received in [t0, t1], minus a period [s]."""
    windows = probe.statuses_between(diag.PLANT_STATUS, t0, t1)
    gaps = [g for s in windows if (g := s.number(diag.KEY_TICK_GAP_MAX)) is not None]
    return max(gaps, default=float("nan")) - topics.CONTROL_PERIOD_S


# --- CPU cost of the profile: three 1 kHz topics between two processes ---------------------------


def _cpu_peer(kind: str, seconds: float) -> None:
    import rclpy  # noqa: PLC0415
    from sensor_msgs.msg import JointState  # noqa: PLC0415

    from eh_msgs_py.qos import CONTROL_QOS  # noqa: PLC0415

    rclpy.init()
    node = rclpy.create_node(f"eh_cpu_{kind}")
    names = [f"/eh_cpu/t{i}" for i in range(3)]
    received = [0]
    if kind == "pub":
        pubs = [node.create_publisher(JointState, name, CONTROL_QOS) for name in names]
        msg = JointState(name=["piston"], position=[0.0], velocity=[0.0])
        period = topics.CONTROL_PERIOD_S
        next_t = time.monotonic()
        end = next_t + seconds
        while time.monotonic() < end:
            next_t += period
            for pub in pubs:
                pub.publish(msg)
            time.sleep(max(0.0, next_t - time.monotonic()))
    else:
        for name in names:
            node.create_subscription(
                JointState, name, lambda _m: received.__setitem__(0, received[0] + 1), CONTROL_QOS
            )
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(f"received {received[0]}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8").rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_cost(rounds: int, seconds: float) -> dict[str, list[float]]:
    """CPU [% of one core] of a publisher + subscriber pair per configuration, alternating rounds."""
    warmup = 3.0
    results: dict[str, list[float]] = {c: [] for c in CONFIGS}
    received: dict[str, list[int]] = {c: [] for c in CONFIGS}
    for _ in range(rounds):
        for config in CONFIGS:
            with lease_domain() as lease:
                env = local_ros_env(lease.domain_id, force=True)
                if config == "no-profile":
                    for name in DDS_PROFILE_VARIABLES:
                        env.pop(name, None)
                argv = [sys.executable, "-m", "eh_bringup.bench.faults", "--cpu-peer"]
                total = warmup + seconds + 1.0
                sub = subprocess.Popen(
                    [*argv, "sub", "--cpu-seconds", str(total + 1.0)],
                    env=env,
                    stdout=subprocess.PIPE,
                    text=True,
                )
                pub = subprocess.Popen([*argv, "pub", "--cpu-seconds", str(total)], env=env)
                time.sleep(warmup)
                c0 = _cpu_s(pub.pid) + _cpu_s(sub.pid)
                time.sleep(seconds)
                c1 = _cpu_s(pub.pid) + _cpu_s(sub.pid)
                pub.wait()
                out, _ = sub.communicate()
                results[config].append(100.0 * (c1 - c0) / seconds)
                received[config].append(int(out.split()[-1]) if out.strip() else 0)
    for config in CONFIGS:
        print(
            f"  {config:10s}: pair CPU {np.median(results[config]):5.1f} % of a core (rounds "
            + " / ".join(f"{v:.1f}" for v in results[config])
            + f"), received {received[config]} of ~{round(3 * (warmup + seconds + 1.0) * 1000)} sent"
        )
    return results


# --- report ---------------------------------------------------------------------------------------


def _fmt(values: Sequence[float], goal: float | None) -> str:
    finite = [v for v in values if np.isfinite(v)]
    if not finite:
        return "-"
    worst, p99 = max(finite), float(np.percentile(finite, 99))
    mark = "" if goal is None else (" ok" if worst <= goal else " MISSED")
    return f"{worst * 1e3:7.1f} / {p99 * 1e3:7.1f}{mark}"


def report(results: Sequence[dict[str, Any]]) -> None:
    """The table: per layout, role and configuration, worst / p99 [ms] of each figure and its goal.

    ``safe``: as the probe received it; ``react``: when the controller published it, from its own
    /diagnostics (the survivor's reaction, without the probe's receive delay); ``sample``: the newest
    sample's arrival at the controller relative to the kill (the sensor data still in flight). A
    second row per run gives the survivor figures over the second before each kill: what the loop
    shows without a fault on this machine, against which the row after the kill reads.
    """
    print(
        f"{'layout':9s} {'role':10s} {'config':10s} {'kills':>5s} {'window':>6s} {'safe ms':>17s} "
        f"{'react ms':>17s} {'sample ms':>15s} {'centre ms':>17s} {'ctrl tick ms':>17s} "
        f"{'sim tick ms':>17s} {'rec gap ms':>15s} recovered"
    )
    for result in results:
        records = result["records"]
        safe_goal = result["stale_timeout_s"] + 2 * topics.CONTROL_PERIOD_S
        centre_goal = result["command_timeout_s"] + 0.010
        column = {key: [r.get(key, float("nan")) for r in records] for key in KillRecord.__dataclass_fields__}
        recovered = sum(bool(r["recovered"]) for r in records)
        print(
            f"{result.get('layout', 'processes'):9s} {result['role']:10s} {result['config']:10s} "
            f"{len(records):5d} {'after':>6s} "
            f"{_fmt(column['safe_s'], safe_goal):>17s} {_fmt(column['react_s'], safe_goal):>17s} "
            f"{_fmt(column['sample_s'], None):>15s} {_fmt(column['centre_s'], centre_goal):>17s} "
            f"{_fmt(column['controller_tick_s'], 0.005):>17s} {_fmt(column['simulator_tick_s'], 0.005):>17s} "
            f"{_fmt(column['recorder_gap_s'], None):>15s} {recovered}/{len(records)}"
        )
        print(
            f"{'':38s} {'before':>6s} {'':>17s} {'':>17s} {'':>15s} {'':>17s} "
            f"{_fmt(column['controller_tick_before_s'], 0.005):>17s} "
            f"{_fmt(column['simulator_tick_before_s'], 0.005):>17s} "
            f"{_fmt(column['recorder_gap_before_s'], None):>15s}"
        )
        stacks = [path for r in records for path in r["stacks"]]
        if stacks:
            print(f"{'':38s} stacks of stalled survivors: {', '.join(stacks)}")
        if result["last_bag_counts"]:
            counts = ", ".join(f"{t} {n}" for t, n in sorted(result["last_bag_counts"].items()))
            print(f"{'':38s} bag of the last restarted recorder: {counts}")
    goals = results[0] if results else {"stale_timeout_s": float("nan"), "command_timeout_s": float("nan")}
    print(
        "worst / p99 over the kills; goals: safe and react <= stale_timeout_s + 2 periods "
        f"({(goals['stale_timeout_s'] + 2e-3) * 1e3:.0f} ms), centre <= command_timeout_s + 10 ms "
        f"({(goals['command_timeout_s'] + 0.01) * 1e3:.0f} ms), tick delay <= 5 ms "
        "(controller: jitter_max_s of its /diagnostics windows, simulator: tick_gap_max_s - 1 ms); "
        "rec gap: longest gap of a surviving 1 kHz topic in the bag; after: the 1 s after the kill, "
        "before: the 1 s before it"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the kill benchmark (see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.faults", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--kills", type=int, default=30, help="kills per role and configuration (0: CPU only)"
    )
    parser.add_argument("--roles", default=",".join(ROLES), help="comma-separated roles to kill")
    parser.add_argument(
        "--layouts",
        default=",".join(LAYOUTS),
        help="comma-separated layouts, as eh-bringup --layout (default: processes,driver); in driver the "
        "reference shares the controller's process and is not killed on its own",
    )
    profile = parser.add_mutually_exclusive_group()
    profile.add_argument("--profile", dest="configs", action="store_const", const=["profile"])
    profile.add_argument("--no-profile", dest="configs", action="store_const", const=["no-profile"])
    parser.add_argument("--stack-on-stall", action="store_true", help="gdb stacks of a survivor that stalls")
    parser.add_argument(
        "--cpu-rounds", type=int, default=3, help="alternating rounds of the CPU cost (0: skip)"
    )
    parser.add_argument("--cpu-seconds", type=float, default=10.0, help="measured seconds per CPU round")
    parser.add_argument("--out", type=Path, default=None, help="run folder (default out/bench/faults/<time>)")
    parser.add_argument("--worker", nargs=3, metavar=("ROLE", "CONFIG", "LAYOUT"), help=argparse.SUPPRESS)
    parser.add_argument("--cpu-peer", choices=("pub", "sub"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.cpu_peer:
        _cpu_peer(args.cpu_peer, args.cpu_seconds)
        return 0
    out = args.out or OUT_DIR / time.strftime("%Y%m%d-%H%M%S")
    if args.worker:
        role, config, layout = args.worker
        name = f"{layout}-{role}-{config}"
        result = run_worker(role, args.kills, config, args.stack_on_stall, out / name, layout)
        (out / f"{name}.json").write_text(json.dumps(result), encoding="utf-8")
        return 0
    roles = [r.strip() for r in args.roles.split(",") if r.strip()]
    unknown = [r for r in roles if r not in ROLES]
    if unknown:
        parser.error(f"unknown role {unknown[0]!r}; choose from {', '.join(ROLES)}")
    layouts = [x.strip() for x in args.layouts.split(",") if x.strip()]
    if any(x not in LAYOUTS for x in layouts):
        parser.error(f"--layouts: choose from {', '.join(LAYOUTS)}")
    configs = args.configs or list(CONFIGS)
    out.mkdir(parents=True, exist_ok=True)
    print(
        f"{args.kills} kills per role, layout ({', '.join(layouts)}) and configuration "
        f"({', '.join(configs)}); run folder {out}",
        flush=True,
    )
    runs = [
        (x, r, c) for x in layouts for r in roles for c in configs if not (x == "driver" and r == "reference")
    ]
    results = []
    for layout, role, config in runs if args.kills > 0 else []:
        started = time.monotonic()
        env = {k: v for k, v in os.environ.items() if k not in DDS_PROFILE_VARIABLES}
        worker = [sys.executable, "-m", "eh_bringup.bench.faults", "--worker", role, config, layout]
        worker += ["--kills", str(args.kills), "--out", str(out)] + (
            ["--stack-on-stall"] * args.stack_on_stall
        )
        code = subprocess.run(worker, env=env, check=False).returncode
        name = f"{layout}-{role}-{config}"
        path = out / f"{name}.json"
        if code != 0 or not path.is_file():
            print(f"  {name}: worker failed (exit {code}); logs in {out / name}")
            continue
        results.append(json.loads(path.read_text(encoding="utf-8")))
        print(f"  {name}: {time.monotonic() - started:.0f} s", flush=True)
    if results:
        report(results)
    if args.cpu_rounds > 0:
        print(f"CPU cost, three 1 kHz topics between two processes, {args.cpu_rounds} alternating rounds:")
        cpu_cost(args.cpu_rounds, args.cpu_seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
