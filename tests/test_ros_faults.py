"""Process faults with real processes (issue 11): a peer SIGKILLed under the running real-time loop.

The simulator is killed and restarted five times within one test, the
controller three times; each time the survivor must react within its
timeout + 0.1 s: the controller's safe command after ``stale_timeout_s``
(50 ms here, as in tests/test_ros_realtime.py, so that scheduling hiccups of
other work on this shared machine do not read as faults), the simulator's
centring of the valve after ``command_timeout_s`` (the preset's 0.1 s, the
steady time it reports on /diagnostics). A bound a loaded machine meets and
the 1 s stall of a Fast DDS shared-memory health check (src/eh_msgs_py/README.md,
"Process faults") does not. Every node runs with the project's DDS profile
(``ros_env``); none maps a shared-memory port. The timing figures over 30
kills per role are the benchmark's business: ``python -m eh_bringup.bench faults``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from conftest import RosProbe, wait_until  # type: ignore[import-not-found]
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from eh_bringup.bench.faults import centring_latency, safe_onset
from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, build_params
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

STALE_TIMEOUT = 0.05
CONTROLLER_PARAMS = {"stale_timeout_s": STALE_TIMEOUT, "reset_after_s": 0.1, "fifo_priority": 0}
MARGIN = 0.1
"""Allowed lateness of a survivor's reaction beyond its own timeout [s]."""


def _start_loop(group: ProcessGroup, tmp_path: Path) -> tuple[Path, float]:
    """Controller, reference and simulator in real time; the params file and the command timeout [s]."""
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={CONTROLLER.name: CONTROLLER_PARAMS}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE, SIMULATOR):
        group.start(node.name, ros_argv(node.executable, [path]))
    return path, float(params[SIMULATOR.name]["command_timeout_s"])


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


def test_simulator_killed_five_times_gives_safe_command_and_error_then_recovers(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params, _ = _start_loop(ros_processes, tmp_path)
    assert _wait_tracking(status, commands, 0.0), "controller never reported OK"
    for name in (CONTROLLER.name, REFERENCE.name, SIMULATOR.name):
        assert _shm_ports(ros_processes[name].pid) == set(), f"{name} maps a shared-memory port"
    delays = []
    for kill in range(5):
        time.sleep(1.0)
        killed = time.monotonic()
        ros_processes[SIMULATOR.name].kill()
        # The first command of the run of safe commands that follows the kill (a tick on the safe
        # command before the kill, which a loaded machine gives now and then, does not count).
        assert wait_until(lambda t0=killed: _safe_onset(commands, t0) is not None, 5.0), (
            f"kill {kill + 1}: no safe command"
        )
        first_safe = _safe_onset(commands, killed) or 0.0
        delays.append(first_safe - killed)
        assert first_safe - killed < STALE_TIMEOUT + MARGIN, f"kill {kill + 1}: {1e3 * delays[-1]:.0f} ms"
        assert wait_until(
            lambda t0=killed: any(
                s.level == diag.ERROR and "stale" in s.message
                for s in _statuses(status, diag.CONTROLLER_STATUS, t0)
            ),
            5.0,
        ), f"kill {kill + 1}: no ERROR naming the stale data"
        time.sleep(0.3)
        held = _commands(commands, time.monotonic() - 0.2)
        assert held, "the controller stopped publishing"
        assert all(u == 0.0 for u in held), "commands must stay at the safe value while the plant is gone"
        restarted = time.monotonic()
        ros_processes.start(SIMULATOR.name, ros_argv(SIMULATOR.executable, [params]))
        assert _wait_tracking(status, commands, restarted), f"kill {kill + 1}: no recovery after the restart"
    print("safe command after SIGKILL [ms]: " + ", ".join(f"{1e3 * d:.1f}" for d in delays))
    recovered = [s for s in _statuses(status, diag.CONTROLLER_STATUS) if s.level == diag.OK]
    assert (recovered[-1].number("faults_total") or 0) >= 5


def test_controller_killed_three_times_the_simulator_centres_the_valve(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params, command_timeout = _start_loop(ros_processes, tmp_path)
    assert _wait_tracking(status, commands, 0.0), "controller never reported OK"
    delays = []
    for kill in range(3):
        time.sleep(1.0)
        killed = time.monotonic()
        ros_processes[CONTROLLER.name].kill()

        def centred(since: float = killed) -> float | None:
            messages, times = status.snapshot()
            received = [
                (t, s)
                for m, t in zip(messages, times, strict=True)
                if t >= since
                for s in diag.parse_diagnostics(m)
                if s.name == diag.PLANT_STATUS
            ]
            return centring_latency(received, since)

        was_centred = wait_until(lambda: centred() is not None, 5.0)
        last = _statuses(status, diag.PLANT_STATUS)[-1].values
        assert was_centred, f"kill {kill + 1}: the valve was not centred; the simulator's last status {last}"
        delays.append(centred() or 0.0)
        assert delays[-1] < command_timeout + MARGIN, (
            f"kill {kill + 1}: centred after {1e3 * delays[-1]:.0f} ms"
        )
        restarted = time.monotonic()
        ros_processes.start(CONTROLLER.name, ros_argv(CONTROLLER.executable, [params]))
        assert _wait_tracking(status, commands, restarted), f"kill {kill + 1}: no recovery after the restart"
    print("valve centred after SIGKILL [ms]: " + ", ".join(f"{1e3 * d:.1f}" for d in delays))
