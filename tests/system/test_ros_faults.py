"""Process faults in the shipped layout (issue 11, issue 27): a peer SIGKILLed under the running loop.

The loop runs as ``eh-bringup run --mode realtime --layout driver`` starts it
(the harvester's layout: reference and controller in the ``container``, the
simulator as a stand-in hardware driver in its own process, the shipped
real-time preset: a 10 ms watchdog, a 0.1 s command timeout). The stand-in
driver is killed and restarted KILLS_DRIVER times, the container KILLS_CONTAINER times.

- Driver killed: the controller's safe command. Judged by the controller's
  own /diagnostics (``fault_since_steady_s``: when the tick that published
  the first safe command ran) against the claim (README: 11.8 ms worst of 30
  kills, goal 12 ms): bound REACT_BOUND_S on the median of the kills. The probe's receive time of that
  command adds the probe's own delivery (its Python executor): measured and
  printed per kill, bounded by DELIVERY_BOUND_S.
- Container killed: the driver centres the valve. Judged from what the rig
  does: the input the valve was driven with, period by period, read from the
  spool samples (recorded by the recorder beside the loop, as eh-bringup runs
  it in this layout) by the plant's own integrator (tests/helpers/rig_physics.py), against
  the claim (101.8 ms, goal 110 ms): bound CENTRE_BOUND_S; the spool then
  comes back to zero. Not from a flag the simulator sets.
- Survivors' ticks: the controller's ``jitter_max_s`` (driver killed) and
  the driver's ``tick_gap_max_s`` minus a period (container killed) over the
  second after each kill, median over the kills, at most TICK_BOUND_S or
  twice their median in the second before the kills (README: 1.5 ms worst,
  on a quiet host).

Every node runs with the project's DDS profile (``ros_env``); none maps a
shared-memory port. The figures over 30 kills per role are the benchmark's
business: ``python -m eh_bringup.bench faults``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, wait_until
from helpers.rig_physics import applied_commands
from sensor_msgs.msg import JointState

from eh_bag.bagread import load_run
from eh_bringup.bench.faults import safe_onset
from eh_bringup.bringup import CONTROLLER, RECORDER, SIMULATOR, RunOptions, build_params, process_set
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REACT_BOUND_S = 0.018
"""The controller's safe command after the driver's death, median over the kills: the claim's 12 ms
plus 6 ms for the host; the watchdog's timeout doubled (20 ms and up to two periods) fails at every
kill. The median, because a stall of a shared host now and then delays one kill's tick: a CI run of
2026-12-21 gave 12.3, 35.4 and 12.1 ms, the controller's ticks 23 ms late in that second [s]."""
DELIVERY_BOUND_S = 0.5
"""The probe's own delivery of that command (its receive time minus the controller's tick): not the
survivor's, printed; 10-93 ms measured on the loaded host of 2026-12-21, a sanity bound only [s]."""
CENTRE_BOUND_S = 0.125
"""The valve centred after the container's death: the claim's 110 ms goal plus 15 ms for the host [s]."""
TICK_BOUND_S = 0.010
"""Survivors' tick lateness after a kill, median over the kills [s], or twice the median of what the same
survivor showed in the second before each kill where the host makes it later. The claim is 1.5 ms on a
quiet host; on the loaded host of 2026-12-21 the controller's windows before the kills reached 8.7 and
10.7 ms and the median after them 5.6 ms: a survivor held up by its dead peer (Fast DDS's 1 s
shared-memory stall of docs/faults.md) fails, the host's own noise does not."""
CENTRE_RESOLUTION_NS = 10_000_000
"""The most the bag's gap may leave between the last period seen open and the first seen centred [ns]."""
SETTLE_S = 1.0
KILLS_DRIVER = 3
KILLS_CONTAINER = 2
"""Kills per test: each bug these guard against shows at every kill; a restart costs 10-30 s on this
host (the figures over 30 kills are the benchmark's)."""


def _layout(tmp_path: Path, record: bool = False) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    """The params file of `eh-bringup run --mode realtime --layout driver`, the params, the processes."""
    options = RunOptions(mode="realtime", record=record, layout="driver")
    params = build_params(options, tmp_path, tmp_path / "bag" if record else None)
    path = write_params_file(tmp_path / "params.yaml", params)
    launches = {
        launch.name: launch for launch in process_set(record=record, layout="driver", mode="realtime")
    }
    return path, params, launches


def _start(group: ProcessGroup, path: Path, launch: Any) -> None:
    group.start(launch.name, ros_argv(launch.executable, [path], args=launch.args))


def _statuses(received: Any, name: str, since: float = 0.0) -> list[diag.StatusReport]:
    return [s for msg in received.since(since) for s in diag.parse_diagnostics(msg) if s.name == name]


def _commands(received: Any, since: float) -> list[float]:
    return [float(msg.effort[0]) for msg in received.since(since)]


def _wait_tracking(status: Any, commands: Any, since: float, timeout: float = 60.0) -> bool:
    """The controller reports OK after ``since`` and its commands move the valve again."""

    def ok() -> bool:
        recent = _statuses(status, diag.CONTROLLER_STATUS, max(since, time.monotonic() - 0.5))
        return (
            bool(recent) and recent[-1].level == diag.OK and any(u != 0.0 for u in _commands(commands, since))
        )

    return bool(wait_until(ok, timeout))


def _safe_onset(commands: Any, killed: float) -> float | None:
    messages, times = commands.snapshot()
    return safe_onset([(t, float(m.effort[0])) for m, t in zip(messages, times, strict=True)], killed)


def _shm_ports(pid: int) -> set[str]:
    with open(f"/proc/{pid}/maps", encoding="utf-8") as maps:
        return {line.split()[-1] for line in maps if "/fastrtps_port" in line}


def _tick_late(status: Any, name: str, key: str, t0: float, t1: float, minus: float) -> float:
    """Largest ``key`` of ``name``'s /diagnostics windows received in [t0, t1], minus ``minus`` [s]."""
    messages, times = status.snapshot()
    values = [
        v - minus
        for m, t in zip(messages, times, strict=True)
        if t0 <= t <= t1
        for s in diag.parse_diagnostics(m)
        if s.name == name and (v := s.number(key)) is not None
    ]
    return max(values, default=float("nan"))


def _report(figures: str, survivor: str, ticks: list[float], ticks_before: list[float]) -> None:
    """Print a test's figures with the survivor's tick lateness after and before the kills [ms]."""
    print(
        f"{figures}; {survivor} tick late in the second after: "
        + ", ".join(f"{1e3 * d:.2f}" for d in ticks)
        + ", before: "
        + ", ".join(f"{1e3 * d:.2f}" for d in ticks_before)
    )


def _assert_survivor_ticks(ticks: list[float], ticks_before: list[float]) -> None:
    """The survivor's ticks after the kills no later than TICK_BOUND_S or twice its own before them."""
    assert float(np.nanmedian(ticks)) < max(TICK_BOUND_S, 2 * float(np.nanmedian(ticks_before))), (
        ticks,
        ticks_before,
    )


def test_driver_killed_gives_the_safe_command_within_the_claim_then_recovers(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    path, params, launches = _layout(tmp_path)
    assert set(launches) == {SIMULATOR.name, "container"}, launches
    for launch in launches.values():
        _start(ros_processes, path, launch)
    assert _wait_tracking(status, commands, 0.0), "controller never reported OK"
    for name in launches:
        assert _shm_ports(ros_processes[name].pid) == set(), f"{name} maps a shared-memory port"
    stale = float(params[CONTROLLER.name]["stale_timeout_s"])
    assert stale == 0.01, "the shipped preset's watchdog"
    reacts, deliveries, ticks, ticks_before = [], [], [], []
    for kill in range(KILLS_DRIVER):
        time.sleep(SETTLE_S)
        killed = time.monotonic()
        ros_processes[SIMULATOR.name].kill()

        # The first command of the run of safe commands that follows the kill (a tick on the safe
        # command before the kill, which a loaded machine gives now and then, does not count).
        def safe(t0: float = killed) -> bool:
            return _safe_onset(commands, t0) is not None

        def stale_error(t0: float = killed) -> bool:
            return any(
                s.level == diag.ERROR and "stale" in s.message
                for s in _statuses(status, diag.CONTROLLER_STATUS, t0)
            )

        assert wait_until(safe, 5.0), f"kill {kill + 1}: no safe command"
        received = (_safe_onset(commands, killed) or 0.0) - killed
        assert wait_until(stale_error, 5.0), f"kill {kill + 1}: no ERROR naming the stale data"
        since = [
            s.number(diag.KEY_FAULT_SINCE)
            for s in _statuses(status, diag.CONTROLLER_STATUS, killed)
            if (s.number(diag.KEY_FAULT_SINCE) or -1.0) >= killed
        ]
        assert since, f"kill {kill + 1}: the controller reports no fault after the kill"
        reacts.append((since[0] or 0.0) - killed)
        deliveries.append(received - reacts[-1])
        time.sleep(max(0.0, killed + 1.15 - time.monotonic()))
        held = _commands(commands, time.monotonic() - 0.2)
        assert held, "the controller stopped publishing"
        assert all(u == 0.0 for u in held), "commands must stay at the safe value while the driver is gone"
        ticks.append(
            _tick_late(status, diag.CONTROLLER_STATUS, diag.KEY_JITTER_MAX, killed, killed + 1.15, 0.0)
        )
        ticks_before.append(
            _tick_late(status, diag.CONTROLLER_STATUS, diag.KEY_JITTER_MAX, killed - 0.9, killed, 0.0)
        )
        restarted = time.monotonic()
        _start(ros_processes, path, launches[SIMULATOR.name])
        assert _wait_tracking(status, commands, restarted), f"kill {kill + 1}: no recovery after the restart"
    _report(
        "safe command after SIGKILL of the driver [ms], the controller's tick: "
        + ", ".join(f"{1e3 * d:.1f}" for d in reacts)
        + "; the probe's delivery on top: "
        + ", ".join(f"{1e3 * d:.1f}" for d in deliveries),
        "controller",
        ticks,
        ticks_before,
    )
    react = float(np.median(reacts))
    assert react < REACT_BOUND_S, f"safe command at median {1e3 * react:.1f} ms after the kill"
    assert float(np.median(deliveries)) < DELIVERY_BOUND_S, deliveries
    _assert_survivor_ticks(ticks, ticks_before)
    recovered = [s for s in _statuses(status, diag.CONTROLLER_STATUS) if s.level == diag.OK]
    assert (recovered[-1].number("faults_total") or 0) >= KILLS_DRIVER


def test_container_killed_the_driver_centres_the_valve(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    # The spool's every period is wanted: the recorder beside the loop (as eh-bringup records in this
    # layout) takes it; the probe's Python executor falls behind a 1 kHz topic on a loaded host.
    path, params, launches = _layout(tmp_path, record=True)
    assert set(launches) == {SIMULATOR.name, RECORDER.name, "container"}, launches
    for launch in launches.values():
        _start(ros_processes, path, launch)
    assert _wait_tracking(status, commands, 0.0), "controller never reported OK"
    assert float(params[SIMULATOR.name]["command_timeout_s"]) == 0.1, "the shipped preset's timeout"
    kills, ticks, ticks_before = [], [], []
    for _ in range(KILLS_CONTAINER):
        time.sleep(SETTLE_S)
        kills.append(time.time_ns())  # the spool's stamps are ROS time, the system clock
        killed = time.monotonic()
        ros_processes["container"].kill()
        time.sleep(max(0.0, killed + 1.15 - time.monotonic()))
        ticks.append(
            _tick_late(status, diag.PLANT_STATUS, diag.KEY_TICK_GAP_MAX, killed, killed + 1.15, 1e-3)
        )
        ticks_before.append(
            _tick_late(status, diag.PLANT_STATUS, diag.KEY_TICK_GAP_MAX, killed - 0.9, killed, 1e-3)
        )
        restarted = time.monotonic()
        _start(ros_processes, path, launches["container"])
        assert _wait_tracking(status, commands, restarted), (
            f"kill {len(kills)}: no recovery after the restart"
        )
    time.sleep(0.5)
    ros_processes[RECORDER.name].stop()  # the bag closed (load_run raises on one that is not)
    run = load_run(tmp_path / "bag", progress=False)
    spool = run.series[topics.SPOOL.name]
    stamps = np.round(spool.stamp * 1e9).astype(np.int64) + run.stamp_origin_ns
    x4, x5 = spool.values["x4"], spool.values["x5"]
    centres, opened = [], []
    for kill, killed_ns in enumerate(kills, start=1):
        inside = (stamps >= killed_ns - 1_000_000_000) & (stamps <= killed_ns + 600_000_000)
        starts, applied, residual = applied_commands(stamps[inside], x4[inside], x5[inside])
        # The rig's input, from the spool: the valve driven until the timeout, then centred (u = 0). The
        # separate recorder misses samples on a loaded host (a CI run of 2026-12-21: 400 pairs of
        # consecutive samples in these 1.6 s): enough pairs before the kill, and the centring resolved.
        assert np.count_nonzero(starts < killed_ns) >= 100, (
            f"kill {kill}: {np.count_nonzero(starts < killed_ns)} spool pairs in the bag before the kill"
        )
        assert float(np.median(residual)) < 1e-9, "the spool does not follow the plant model"
        before = applied[starts < killed_ns]
        assert np.any(np.abs(before) > 1e-4), f"kill {kill}: the valve was not driven before the kill"
        open_after = np.flatnonzero((starts >= killed_ns) & (np.abs(applied) > 1e-9))
        last_open = starts[open_after[-1]] if open_after.size else killed_ns
        centred = (starts > last_open) & (np.abs(applied) <= 1e-9)
        assert centred.any(), (
            f"kill {kill}: the valve was never centred; input after the kill "
            f"{applied[starts >= killed_ns][-5:]}"
        )
        # Centred after the last period seen open and by the first seen centred: the latter is the figure.
        first_centred = int(starts[np.argmax(centred)])
        assert first_centred - last_open <= CENTRE_RESOLUTION_NS, (
            f"kill {kill}: the bag leaves {(first_centred - last_open) * 1e-6:.1f} ms around the centring"
        )
        centres.append((first_centred - killed_ns) * 1e-9)
        opened.append((int(last_open) - killed_ns) * 1e-9)
        excursion = float(np.max(np.abs(x4[inside & (stamps < killed_ns)])))
        late = inside & (stamps > killed_ns + 450_000_000)
        assert np.all(np.abs(x4[late]) < 1e-3 * excursion), (
            f"kill {kill}: the spool did not come back to zero"
        )
    _report(
        "valve centred after SIGKILL of the container [ms], by the spool: "
        + ", ".join(f"{1e3 * d:.1f}" for d in centres),
        "driver",
        ticks,
        ticks_before,
    )
    assert max(centres) < CENTRE_BOUND_S, f"valve centred {1e3 * max(centres):.1f} ms after the kill"
    assert min(opened) > 0.09, "centred before the command timeout: the valve did not hold the last command"
    _assert_survivor_ticks(ticks, ticks_before)
