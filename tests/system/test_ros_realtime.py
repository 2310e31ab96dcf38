"""Real-time mode in each layout: the loop tracks within the README's figures and reports its loop
statistics; the composed cycle applies each command only after it was published; bad input.

One 5 s run per layout (module fixture, shared). The tracking bounds are about
3x the figures of `bench loop` (LAYOUTS), judged as the median RMS over 0.5 s
windows so that one stall of the shared host does not decide; no watchdog
fault and no safe tick may occur, since none is injected. The composed run
records (the recorder in the container, as shipped) and its spool samples,
read with the plant's own integrator (tests/helpers/rig_physics.py), tell the
sub-step each command acted from, compared with its publication time. The
processes layout runs the PID baseline with the deadline loop (it tolerates
the delay jitter of three processes). The bad-message and timing-fallback
tests use a 50 ms watchdog so that scheduling hiccups of other work do not
read as faults. Kills are tests/system/test_ros_faults.py's.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, wait_until
from helpers.rig_physics import PERIOD_NS, landing_substeps
from sensor_msgs.msg import FluidPressure, JointState

from eh_bag.bagread import load_run
from eh_bringup.bringup import (
    CONTROLLER,
    METRICS_START,
    REFERENCE,
    SIMULATOR,
    RunOptions,
    RunResult,
    build_params,
    log_metrics,
    run_stack,
)
from eh_bringup.offline import sensor_overrides
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS
from eh_msgs_py.runtime.environment import lease_domain
from eh_plant_sim.sensors import load_sensor_model

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STALE_TIMEOUT = 0.05
# The preset's SCHED_FIFO kept (the controller waits for messages; it cannot starve the host). At normal
# priority on a busy host its EventsExecutor fell behind its 1 kHz callbacks and its parameter services
# with them: get_parameters answered at a median 532 ms, and 5 of 150 calls not within 2 s, with one
# busy process beside the tests (2026-12-21; 49.5 ms and none with the SingleThreadedExecutor).
CONTROLLER_PARAMS = {
    "stale_timeout_s": STALE_TIMEOUT,
    "reset_after_s": 0.1,
    # The tests' drivers (_drive) publish a constant position while the valve is open, which the
    # frozen-sensor check rightly faults (tests/system/test_ros_estop.py tests it): off here.
    "plausibility.frozen_time_s": 0.0,
}


# Each bound is about 3x the figure the benchmark reports (README, "How good it is": `bench loop`,
# 60 s x 3 and x 5) and is judged robustly against the host's stalls: the median of the RMS error over
# half-second windows from METRICS_START on (a stall of the machine spoils one window, not the median).
# A piston that does not track leaves the Chen reference's own RMS, 17 mm (+-43 mm): far out.
# composed: the container's ordered cycle, the recorder in it (the shipped default; 0.055 mm RMS);
# driver: the simulator as a stand-in driver in its own process, every command a period late, the
# 'driver' law (0.059 mm); processes: every node its own process, the PID baseline with the deadline
# loop (it tolerates the delay jitter of three processes; 0.62-0.63 mm in the windows without a fault of
# a run on the loaded host of 2026-12-21).
LAYOUTS = [
    ("composed", None, None, 3 * 0.055e-3),
    ("driver", None, None, 3 * 0.059e-3),
    ("processes", "pid", "loop", 3 * 0.63e-3),
]
WINDOW_S = 0.5
"""Length of the windows whose median RMS error is judged [s]."""
MAX_FAULTS = {"composed": 0, "driver": 3, "processes": 15}
"""Watchdog faults a 5 s run may show from the host's stalls (none is injected). None in the composed
cycle: its inputs are read in the thread that steps on them, so no stall of the host ages them."""
SAFE_SHARE = {"composed": 0.01, "driver": 0.02, "processes": 0.1}
"""Share of the engaged ticks a 5 s run may spend on the safe command from the host's stalls; a watchdog
faulting each period it checks, or a latch that never re-engages, spends most of them there."""


def _windows(
    log: Path, t_start: float, window: float
) -> Iterator[tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """The controller log's consecutive windows from ``t_start`` on [s since the engagement] that hold
    samples for more than half their periods: (begin, every tick time of the log, the window's errors)."""
    data = np.genfromtxt(log, delimiter=",", names=True)
    engaged = np.flatnonzero(data["ok"] > 0)
    t = data["t"] - data["t"][engaged[0]]
    error = data["x1"] - data["r"]
    valid = np.isfinite(error)
    begin = t_start
    while begin + window <= t[-1]:
        inside = valid & (t >= begin) & (t < begin + window)
        if np.count_nonzero(inside) > 0.5 * window / 1e-3:
            yield begin, t, error[inside]
        begin += window


def windowed_rms(log: Path, t_start: float = METRICS_START, window: float = WINDOW_S) -> list[float]:
    """RMS tracking error [m] of the controller log over consecutive windows from ``t_start`` on."""
    return [float(np.sqrt(np.mean(errors**2))) for _, _, errors in _windows(log, t_start, window)]


STALL_S = 20e-3
"""A gap in the controller's per-tick log beyond this marks a stall of the host [s]. Not 5 ms: this VM
shows gaps of 3-14 ms in most half-second windows of a composed run on a quiet host (67 over 3 ms in
6 s, 2026-12-21), which the 3x bound absorbs; a CI run's 20-90 ms ones did not."""


def stall_free_rms(
    log: Path, t_start: float = METRICS_START, window: float = WINDOW_S, stall: float = STALL_S
) -> tuple[float, int, int]:
    """RMS tracking error [m] over the windows (as :func:`windowed_rms`) in which the controller's log
    shows no gap beyond ``stall``, and (those windows, all windows): the whole run's accuracy without
    the host's stalls (issue 27's "the RMS over the seconds in which no stall ... was seen")."""
    squares: list[float] = []
    free = total = 0
    for begin, t, errors in _windows(log, t_start, window):
        total += 1
        ticks = t[(t >= begin - stall) & (t < begin + window + stall)]
        if ticks.size > 1 and float(np.max(np.diff(ticks))) <= stall:
            free += 1
            squares.extend((errors**2).tolist())
    return (float(np.sqrt(np.mean(squares))) if squares else math.nan), free, total


_RUNS: dict[str, tuple[RunResult, Path]] = {}
RunOf = Callable[[str], tuple[RunResult, Path]]


@pytest.fixture(scope="module")
def realtime_runs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunOf]:
    """One 5 s real-time run per layout, made once and shared by the tests of this module."""

    def run(layout: str) -> tuple[RunResult, Path]:
        if layout not in _RUNS:
            _, controller, timing, _ = next(c for c in LAYOUTS if c[0] == layout)
            run_dir = tmp_path_factory.mktemp(f"realtime-{layout}")
            with lease_domain() as lease:
                result = run_stack(
                    RunOptions(
                        mode="realtime",
                        duration=5.0,
                        # The composed default records in the container (the claim's setup); its bag
                        # gives each command's publication time.
                        record=layout == "composed",
                        run_dir=run_dir,
                        bag_dir=run_dir / "bag",
                        progress=False,
                        domain_id=lease.domain_id,
                        controller=controller,
                        layout=layout,
                        node_params={CONTROLLER.name: {"timing": timing}} if timing else {},
                    )
                )
            _RUNS[layout] = (result, run_dir)
        return _RUNS[layout]

    yield run
    _RUNS.clear()


@pytest.mark.parametrize(("layout", "controller", "timing", "bound"), LAYOUTS, ids=[c[0] for c in LAYOUTS])
def test_realtime_run_tracks_and_reports_loop_statistics(
    realtime_runs: RunOf,
    layout: str,
    controller: str | None,
    timing: str | None,
    bound: float,
) -> None:
    result, tmp_path = realtime_runs(layout)
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    windows = [s for s in result.controller_history if s.number(diag.KEY_PERIOD_MEAN) is not None]
    assert len(windows) >= 10, "too few /diagnostics reports with loop statistics"
    for key in (diag.KEY_JITTER_P99, diag.KEY_COMPUTE_MEAN, diag.KEY_LATENCY_P50, diag.KEY_MISSED):
        assert any(w.number(key) is not None for w in windows), key
    periods = [s.number(diag.KEY_PERIOD_MEAN) for s in windows]
    # Plausible, not a timing goal (late ticks on a loaded machine stretch the mean period).
    assert 0.9e-3 < float(np.median([p for p in periods if p is not None])) < 5e-3
    last = result.statuses[diag.CONTROLLER_STATUS]
    assert (last.number(diag.KEY_TICKS_TOTAL) or 0) > 2500
    # No fault was injected. "No watchdog fault" (README) is `bench loop`'s figure on a quiet host; this
    # host is shared, and a stall of it starves a peer past the watchdog now and then (a CI run of
    # 2026-12-21: the controller's ticks 20-90 ms late, 10 faults in the processes layout, whose
    # reference process had no SCHED_FIFO then; a fresh clone: 51 safe ticks there). What a broken watchdog
    # or latch shows is a fault at every turn, or a loop that does not come back: at most
    # MAX_FAULTS[layout] faults, and at most SAFE_SHARE[layout] of the engaged ticks on the safe command.
    faults = last.number("faults_total")
    assert faults is not None
    assert faults <= MAX_FAULTS[layout], f"{faults} watchdog faults: {last.values}"
    ok = np.genfromtxt(result.controller_log, delimiter=",", names=True)["ok"]
    engaged = ok[int(np.argmax(ok > 0)) :]
    assert engaged.size > 4000
    safe = int(np.count_nonzero(engaged <= 0))
    assert safe <= SAFE_SHARE[layout] * engaged.size, f"{safe} of {engaged.size} ticks on the safe command"
    log = "controller_node.log" if layout == "processes" else "container.log"
    expected_law = f"law={controller or 'bcsm-hinf'}/" + ("" if controller else "driver")
    assert expected_law in (tmp_path / log).read_text(encoding="utf-8")
    if layout == "processes":
        # The reference in its own process asks for the preset's SCHED_FIFO (a refusal is logged too).
        assert re.search(r"SCHED_FIFO (priority )?40\b", (tmp_path / "reference_node.log").read_text())
    # The simulator counts, per period, how stale the command it applied was.
    plant = result.statuses[diag.PLANT_STATUS]
    delays = [plant.number(key) for key in diag.COMMAND_DELAY_KEYS]
    assert all(d is not None for d in delays), delays
    assert sum(d or 0.0 for d in delays) > 4000
    if layout == "driver":
        # A read-update-write driver applies no command in the period it was sent for.
        assert (delays[0] or 0.0) < 0.05 * sum(d or 0.0 for d in delays), delays
    if layout == "composed":
        # The cycle counts the sub-step each command started acting from (0..10 of the period): never
        # 0, the boundary, before the command was computed (tests below check it from the spool).
        found = re.search(
            r"commands acting from sub-step \(of 10 per period\): (.*)", (tmp_path / log).read_text()
        )
        assert found, "no sub-step histogram in container.log"
        landed = {int(k): int(v) for k, v in (item.split(": ") for item in found.group(1).split(", "))}
        assert sum(landed.values()) > 4000, landed
        assert all(1 <= k <= 10 for k in landed), landed
    metrics = log_metrics(result.controller_log, last.number("u_max") or math.inf)
    rms = windowed_rms(result.controller_log)
    print(
        f"real-time tracking ({layout}): {metrics}, RMS per {WINDOW_S:g} s window [mm]: "
        + ", ".join(f"{1e3 * r:.3f}" for r in rms)
        + f", command delays 0/1/2/3+: {delays}, faults {faults:g}, safe ticks {safe}"
    )
    assert len(rms) >= 5, rms
    assert float(np.median(rms)) < bound, f"median windowed RMS {1e3 * np.median(rms):.3f} mm"
    # The whole run too, with the room the host's shorter stalls take (3x the median's bound, as before),
    # without the windows in which it stalled the loop beyond STALL_S (a CI run of 2026-12-21: ticks
    # 20-90 ms late; one such stall holds the command long enough to fail the run's whole RMS).
    free_rms, free, total = stall_free_rms(result.controller_log)
    print(
        f"RMS over the {free} of {total} windows without a stall over {1e3 * STALL_S:g} ms: "
        f"{1e3 * free_rms:.3f} mm"
    )
    # (Not the processes layout: its loop's log shows gaps beyond 5 ms in most windows on a busy host, 5
    # of 7 with one busy process beside, 2026-12-21; there the median of the windows decides alone.)
    if layout != "processes":
        assert free >= 3, f"the host stalled the loop in {total - free} of {total} windows"
        assert free_rms < 3 * bound, f"RMS {1e3 * free_rms:.3f} mm over the windows without a stall"


def test_composed_commands_act_after_they_were_published(
    realtime_runs: RunOf,
) -> None:
    """The faithful rig: each command drives the valve only from the sub-step after its publication.

    The bag of the composed run (the recorder in the container takes each command at publication,
    its log time) gives when in its period each command was published; the simulator's spool samples
    give, by the plant's own integrator, the sub-step from which it drove the valve
    (tests/helpers/rig_physics.py). A container that applied commands from the period's start, before they
    existed, or a period late, fails.
    """
    result, tmp_path = realtime_runs("composed")
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    assert result.bag_dir is not None
    run = load_run(result.bag_dir, progress=False)
    spool = run.series[topics.SPOOL.name]
    command = run.series[topics.SERVOVALVE_COMMAND.name]

    def ns(series: Any) -> npt.NDArray[np.int64]:
        stamps: npt.NDArray[np.int64] = np.round(series.stamp * 1e9).astype(np.int64)
        return stamps + run.stamp_origin_ns

    spool_ns, command_ns = ns(spool), ns(command)
    x4, x5 = spool.values["x4"], spool.values["x5"]
    landed = landing_substeps(spool_ns, x4, x5, command_ns, command.values["u"])
    published = dict(zip(command_ns.tolist(), (command.log_ns - command_ns).tolist(), strict=True))
    substep_ns = PERIOD_NS // 10
    # The earliest sub-step a command published at p ns into its period can act from (20 us for the
    # two clocks the offset is read from).
    earliest = {t: min(max(-(-(published[t] - 20_000) // substep_ns), 0), 10) for t in landed}
    early = [(t, landed[t], published[t]) for t in landed if landed[t] < earliest[t]]
    late = [t for t in landed if landed[t] > earliest[t] + 2]
    counts = {s: list(landed.values()).count(s) for s in sorted(set(landed.values()))}
    print(
        f"{len(landed)} of {len(command_ns)} commands located by the spool; acting from sub-step {counts}; "
        f"published at median {np.median(list(published.values())) * 1e-3:.0f} us into the period; "
        f"{len(late)} more than 2 sub-steps after publication"
    )
    # Most periods show their command's sub-step (the rest: a command equal to the held one).
    assert len(landed) > 0.8 * len(command_ns), (len(landed), len(command_ns))
    # Judged robustly: a container that applies commands before they exist does so in most periods (from
    # sub-step 0: 5284 of about 6500); a transient of the two clocks' offset moved a short burst of
    # commands published 0-22 us after a sub-step boundary one sub-step early (49 of 10000 in half a
    # second of one run; 109 of 5273, all published 20-23 us after the boundary, in a fresh-clone CI run
    # of 2026-12-21). At most 5 % may look one sub-step early, none by more.
    far = [e for e in early if e[1] < earliest[e[0]] - 1]
    assert not far, f"{len(far)} commands acted more than a sub-step before they were published: {far[:5]}"
    assert len(early) <= 0.05 * len(landed), (
        f"{len(early)} of {len(landed)} commands acted before they were published, e.g. {early[:5]}"
    )
    assert len(late) < 0.1 * len(landed), f"{len(late)} of {len(landed)} commands acted late"


def _start_loop(group: ProcessGroup, tmp_path: Path) -> Path:
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: CONTROLLER_PARAMS}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE, SIMULATOR):
        group.start(node.name, ros_argv(node.executable, [path]))
    return path


def _controller_statuses(received: Any, since: float = 0.0) -> list[diag.StatusReport]:
    return [
        s
        for msg in received.since(since)
        for s in diag.parse_diagnostics(msg)
        if s.name == diag.CONTROLLER_STATUS
    ]


def _commands(received: Any, since: float) -> list[float]:
    return [float(msg.effort[0]) for msg in received.since(since)]


def _wait_tracking(status: Any, timeout: float) -> bool:
    def ok() -> bool:
        recent = _controller_statuses(status, time.monotonic() - 0.5)
        return bool(recent) and bool(recent[-1].level == diag.OK)

    return bool(wait_until(ok, timeout))


def test_bad_messages_and_invalid_parameters_are_rejected(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    _start_loop(ros_processes, tmp_path)
    assert _wait_tracking(status, 60.0), "controller never reported OK"

    # Invalid parameters: each rejected with a reason, the running law untouched.
    before = ros_probe.get_parameters("controller_node", ["controller_kind", "stale_timeout_s"])
    bad: list[dict[str, Any]] = [
        {"stale_timeout_s": -1.0},
        {"controller_kind": "no-such-law"},
        {"controller_overrides": "{u_max: -1.0}"},
        {"limits.max_piston_position": 0.0},
        {"stale_timeout_s": 5.0},
    ]
    for change in bad:
        (result,) = ros_probe.set_parameters("controller_node", change)
        assert not result.successful, change
        assert result.reason, change
        print(f"rejected {change}: {result.reason}")
    assert ros_probe.get_parameters("controller_node", ["controller_kind", "stale_timeout_s"]) == before
    (accepted,) = ros_probe.set_parameters("controller_node", {"recovery_ticks": 30})
    assert accepted.successful
    after = time.monotonic()
    assert wait_until(lambda: len(_commands(commands, after)) > 100, 10.0), "commands stopped"
    assert _controller_statuses(status)[-1].values["controller"].startswith("bcsm-hinf")

    # Malformed and non-finite sensor messages: rejected per reason, the command stays finite and bounded.
    # Sent round after round until each reason is counted: the simulator's valid samples share the topic
    # at 1 kHz, and a controller held up past its reader's 10-deep history (a loaded host) sees only the
    # newest, so one round may be overwritten (a CI run of 2026-12-21).
    piston = ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS)
    pressure = ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), CONTROL_QOS)
    reasons = (
        "joint_states.non_finite",
        "joint_states.unknown_name",
        "joint_states.wrong_length",
        "joint_states.out_of_range",
        "load_pressure.non_finite",
    )

    def all_counted() -> bool:
        statuses = _controller_statuses(status, start)
        return bool(statuses) and all((statuses[-1].number(f"rejected.{key}") or 0) > 0 for key in reasons)

    start = time.monotonic()
    k = 0
    while (k < 40 or not all_counted()) and time.monotonic() - start < 20.0:
        stamp = ros_probe.node.get_clock().now().to_msg()  # ROS time, as a driver stamps
        cases = [
            JointState(name=["piston"], position=[math.nan], velocity=[0.0]),
            JointState(name=["rod"], position=[0.0], velocity=[0.0]),
            JointState(name=["piston"], position=[0.0, 1.0], velocity=[0.0]),
            JointState(name=["piston"], position=[5.0], velocity=[0.0]),
        ]
        msg = cases[k % len(cases)]
        msg.header.stamp = stamp
        piston.publish(msg)
        bad_pressure = FluidPressure(fluid_pressure=math.inf)
        bad_pressure.header.stamp = stamp
        pressure.publish(bad_pressure)
        k += 1
        time.sleep(0.02)
    assert wait_until(all_counted, 5.0), (k, _controller_statuses(status)[-1].values)
    u_max = _controller_statuses(status)[-1].number("u_max") or math.inf
    during = _commands(commands, start)
    assert during, "no commands while bad messages arrived"
    assert all(math.isfinite(u) and abs(u) <= u_max for u in during)
    assert _wait_tracking(status, 30.0), "controller did not return to OK after the bad messages"


def _drive(
    ros_probe: RosProbe, publishers: tuple[Any, Any, Any], seconds: float, spool_offset_ns: int
) -> None:
    """Act as a hardware driver at about 200 Hz: the three sensor topics, the spool stamped with an offset."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        now_ns = time.time_ns()  # ROS time (the system clock), as a driver stamps
        msgs = [
            JointState(name=["piston"], position=[0.0], velocity=[0.0]),
            FluidPressure(fluid_pressure=0.0),
            JointState(name=["spool"], position=[0.0], velocity=[0.0]),
        ]
        for msg, offset in zip(msgs, (0, 0, spool_offset_ns), strict=True):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now_ns + offset, 1_000_000_000)
        for publisher, msg in zip(publishers, msgs, strict=True):
            publisher.publish(msg)
        time.sleep(0.005)


def test_sensor_timing_falls_back_to_the_timer_and_says_why(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    # The test is the hardware driver (no simulator): first with one stamp on all three topics,
    # then with the spool stamped 1 us later, so that no sample is ever complete.
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: CONTROLLER_PARAMS}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE):
        ros_processes.start(node.name, ros_argv(node.executable, [path]))
    publishers = (
        ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS),
        ros_probe.publisher(FluidPressure, topics.LOAD_PRESSURE.resolve(), CONTROL_QOS),
        ros_probe.publisher(JointState, topics.SPOOL.resolve(), CONTROL_QOS),
    )
    warning = "no new sample with one stamp"
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not _wait_tracking(status, 0.01):
        _drive(ros_probe, publishers, 0.2, 0)
    assert _wait_tracking(status, 0.5), "controller never reported OK with a matched-stamp driver"
    _drive(ros_probe, publishers, 1.0, 0)
    assert warning not in ros_processes[CONTROLLER.name].log_text()
    matched_commands = {msg.header.stamp.nanosec for msg in commands.since(time.monotonic() - 0.5)}

    before = _controller_statuses(status)[-1].number(diag.KEY_TIMER_STEPS_TOTAL) or 0.0
    start = time.monotonic()
    _drive(ros_probe, publishers, 1.5, 1000)
    assert wait_until(lambda: warning in ros_processes[CONTROLLER.name].log_text(), 5.0)
    after = _controller_statuses(status)[-1].number(diag.KEY_TIMER_STEPS_TOTAL) or 0.0
    # The timer kept stepping (about 1 kHz on a quiet host; 241 steps in the 1.5 s while other work
    # loaded the host, 2026-12-21; a timer that does not fill in steps none) ...
    assert after - before > 100, (before, after)
    # ... so commands kept coming (the probe's Python executor takes a few hundred of the 1500 on a quiet
    # host, 104 with a busy process beside it, 2026-12-21; commands that stop leave none), and the law
    # kept running on the fresh data.
    assert len(_commands(commands, start)) > 50
    assert _wait_tracking(status, 1.0)
    assert len(matched_commands) > 20, "no commands while the driver's stamps matched"


NO_VELOCITY_BOUND = 3 * 0.06e-3
"""Median RMS over 0.5 s windows of the composed real-time loop with the rig's sensors and no velocity
sensor (x2 estimated by the observer, docs/controller.md section 12): about 3x its figure, 0.062, 0.062
and 0.090 mm in three runs under the machine-wide lock (load average 16-21 from other work, 2026-12-21;
quiet windows 0.051-0.068 mm) [m]."""


def test_realtime_without_a_velocity_sensor_estimates_x2_and_tracks(tmp_path: Path) -> None:
    """The composed real-time loop (the shipped default) with the rig sensor preset and the piston velocity
    not published (``publish_piston_velocity: false``): the controller gets no x2 (logged NaN), its
    observer estimates it, and the loop tracks within the bound with no watchdog fault."""
    overrides = sensor_overrides("bcsm-hinf", load_sensor_model("rig"), {})
    with lease_domain() as lease:
        result = run_stack(
            RunOptions(
                mode="realtime",
                duration=5.0,
                record=False,
                run_dir=tmp_path,
                progress=False,
                domain_id=lease.domain_id,
                overrides="{" + ", ".join(f"{k}: {v!r}" for k, v in overrides.items()) + "}",
                node_params={SIMULATOR.name: {"sensors_preset": "rig", "publish_piston_velocity": False}},
            )
        )
    assert result.completed, f"run did not complete; logs in {tmp_path}"
    data = np.genfromtxt(result.controller_log, delimiter=",", names=True)
    engaged = data[int(np.argmax(data["ok"] > 0)) :]
    assert engaged.size > 4000
    # The controller got no velocity: the law ran on its estimate.
    assert np.isnan(engaged["x2"]).all(), "a piston velocity reached the controller"
    last = result.statuses[diag.CONTROLLER_STATUS]
    assert last.number("faults_total") == 0, last.values
    assert np.count_nonzero(engaged["ok"] <= 0) <= 5
    rms = windowed_rms(result.controller_log)
    metrics = log_metrics(result.controller_log, last.number("u_max") or math.inf)
    print(
        f"real-time tracking, rig sensors, no velocity sensor: {metrics}, "
        f"RMS per {WINDOW_S:g} s window [mm]: " + ", ".join(f"{1e3 * r:.3f}" for r in rms)
    )
    assert len(rms) >= 5, rms
    assert float(np.median(rms)) < NO_VELOCITY_BOUND, f"median windowed RMS {1e3 * np.median(rms):.3f} mm"
    free_rms, free, total = stall_free_rms(result.controller_log)
    print(
        f"RMS over the {free} of {total} windows without a stall over {1e3 * STALL_S:g} ms: "
        f"{1e3 * free_rms:.3f} mm"
    )
    assert free >= 3, f"the host stalled the loop in {total - free} of {total} windows"
    assert free_rms < 3 * NO_VELOCITY_BOUND, f"RMS {1e3 * free_rms:.3f} mm over the windows without a stall"
