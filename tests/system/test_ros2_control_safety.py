"""What a contract driver gets holds on a ros2_control rig too (issue 30): the e-stop's latch, the
lifecycle over the services, the envelope (LIMIT) and a best-effort /joint_states.

Real processes over real DDS: the stand-in rig (``python -m eh_bringup.rig_standin``, its own process,
/joint_states as joint_state_broadcaster publishes it, Float64MultiArray commands as
forward_command_controller takes them; ``--command-log``: every command it took, on the steady clock)
and the loop in the ros2_control mode (the container with reference, controller and the adapter, as
``eh-bringup run --mode realtime --no-sim --ros2-control FILE`` starts it), the operator's panel
another process (tests/helpers/estop_panel.py). What is judged is what the rig received. Real-time runs of a
few seconds: run them under ``flock /tmp/eh-rt.lock``.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, safety, wait_until
from helpers.safety import NODE
from lifecycle_msgs.msg import State, Transition  # type: ignore[import-untyped]
from rclpy.qos import ReliabilityPolicy
from test_ros_lifecycle import Lifecycle  # type: ignore[import-not-found]

from eh_bringup.bringup import CONTROLLER, RunOptions, build_params, process_set
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import topics
from eh_msgs_py.qos import DIAGNOSTICS_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "src" / "eh_bringup" / "urdf" / "eh_rig.urdf"
BIN = Path(sys.executable).parent
CONTROLLER_PARAMS = {"stale_timeout_s": 0.05, "reset_after_s": 0.1}
"""As tests/system/test_ros_estop.py: a loaded test machine gives no stale faults that would hide the
latch. The controller keeps the preset's SCHED_FIFO priority, as eh-bringup runs it (the stand-in's
loop has one too): with normal scheduling the container took about 100 of the 1000 samples a second at a load
average of 20 on this 2-core machine, and its services went unanswered."""
SETTLE = 0.05
"""A command the rig took this long after the report of a transition came after it [s] (1 kHz)."""
QUIET = 0.2
"""After a deactivate, commands the rig takes later than this [s] would be commands of an inactive
controller (the deactivate's safe command and the rig's next boundary take a few ms)."""


def _standin(group: ProcessGroup, tmp_path: Path, *args: str) -> tuple[Path, Path]:
    report, commands = tmp_path / "standin.json", tmp_path / "commands.csv"
    argv = [sys.executable, "-m", "eh_bringup.rig_standin", "--duration", "300", "--report", str(report)]
    group.start("rig_standin", [*argv, "--command-log", str(commands), *args])
    return report, commands


def _commands(path: Path) -> np.ndarray:
    """(t [s] steady, the same clock as time.monotonic() here; u) of every command the rig took."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=None)
    return np.column_stack((data["t_ns"] * 1e-9, data["u"].astype(float)))


def _stop(group: ProcessGroup, report: Path) -> dict[str, Any]:
    group.stop_all()
    data: dict[str, Any] = json.loads(report.read_text(encoding="utf-8"))
    return data


def _rig_map(tmp_path: Path, **keys: str) -> Path:
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(keys), encoding="utf-8")
    return path


def _start_loop(group: ProcessGroup, tmp_path: Path, rig: Path) -> None:
    """The processes of ``eh-bringup run --mode realtime --no-sim --ros2-control rig --no-record``,
    started here so that the test holds the run while it drives the panel and the lifecycle."""
    options = RunOptions(
        mode="realtime",
        record=False,
        simulator=False,
        ros2_control=rig,
        node_params={CONTROLLER.name: CONTROLLER_PARAMS},
    )
    params = write_params_file(tmp_path / "params.yaml", build_params(options, tmp_path, None))
    launches = process_set(simulator=False, record=False, mode="realtime", ros2_control=rig)
    assert [p.executable for p in launches] == ["container"]  # reference, controller and the adapter
    for launch in launches:
        group.start(launch.name, ros_argv(launch.executable, [params], args=launch.args))


def test_estop_latch_and_lifecycle_reach_a_ros2_control_rig(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    """Engaged: every command the rig takes is 0.0 until the deliberate reset (refused while the panel
    says true; the latch holds when the panel dies, says false, across a deactivate / activate); then
    the law commands the rig again. Deactivated while tracking: the rig's last command is the safe
    one, nothing after it until the activation."""
    report, command_log = _standin(ros_processes, tmp_path)
    status = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    _start_loop(ros_processes, tmp_path, _rig_map(tmp_path))

    assert wait_until(lambda: safety.is_tracking(status), 90.0), "the law never engaged"
    lifecycle = Lifecycle(ros_probe, NODE)
    windows: list[tuple[float, float]] = []
    """(deactivated, the activation requested) steady times: no commands expected in them."""

    # The e-stop, engaged by another process.
    start = time.monotonic()
    panel = safety.panel(ros_processes, "panel_on", "publish", "true")
    engaged = safety.first_report(status, start, "engaged")
    refused = safety.reset(ros_processes, "reset_refused")
    assert refused.get("success") is False, refused
    panel.kill()
    released = time.monotonic()
    safety.panel(ros_processes, "panel_off", "publish", "false")
    safety.first_report(status, released, "latched")
    # A deactivate / activate does not reset it.
    assert lifecycle.change(Transition.TRANSITION_DEACTIVATE)
    deactivated = time.monotonic()
    time.sleep(0.5)
    windows.append((deactivated, time.monotonic()))  # to the activation's request: it acts before the reply
    assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
    safety.still_latched_after_activation(status)
    reset_at, cleared = safety.reset_until_tracking(ros_processes, status)
    time.sleep(1.0)

    # The lifecycle while tracking: the deactivate's safe command reaches the rig, then nothing.
    before_deactivate = time.monotonic()
    assert lifecycle.change(Transition.TRANSITION_DEACTIVATE)
    deactivated = time.monotonic()
    assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
    time.sleep(1.0)
    activated = time.monotonic()
    windows.append((deactivated, activated))
    assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
    assert wait_until(lambda: safety.is_tracking(status), 30.0), "not tracking after the second activation"
    time.sleep(1.0)

    ros_processes.stop_all()
    standin = json.loads(report.read_text(encoding="utf-8"))
    commands = _commands(command_log)
    t, u = commands[:, 0], commands[:, 1]
    assert standin["commands"] == t.size, standin

    # Latched: every command the rig took from the engaged report (a settling margin: the latch was set
    # before it went out) to the reset is 0.0, and there were many (not a rig that got nothing).
    safety.assert_latched(t, u, engaged + SETTLE, reset_at, more_than=1000)
    assert (u[(t >= cleared) & (t < before_deactivate)] != 0.0).any(), "no law command after the reset"
    # Inactive: nothing taken by the rig after the deactivate's last word (QUIET), which is 0.0.
    for down, up in windows:
        inside = t[(t > down + QUIET) & (t < up)]
        assert not inside.size, f"{inside.size} commands taken while inactive"
    last = u[t <= deactivated + QUIET]
    assert last.size
    assert last[-1] == 0.0, last[-5:]
    # The law engaged before the deactivate, so that the last word is the safe command, not a law's 0.
    assert (u[(t > before_deactivate - 0.5) & (t < before_deactivate)] != 0.0).any()
    assert (u[t > activated] != 0.0).any(), "no law command after the second activation"


def _reliability(probe: RosProbe, topic: str, node_name: str, timeout: float = 60.0) -> list[Any]:
    """Reliability of ``node_name``'s subscriptions of ``topic``, as the graph reports them."""
    found: list[Any] = []

    def seen() -> bool:
        with probe._lock:
            infos = probe.node.get_subscriptions_info_by_topic(topic)
        found[:] = [i.qos_profile.reliability for i in infos if i.node_name == node_name]
        return bool(found)

    assert wait_until(seen, timeout), f"no subscription of {topic} by {node_name}"
    return found


def _run(tmp_path: Path, env: dict[str, str], rig: Path, duration: float, *extra: str) -> dict[str, Any]:
    """``eh-bringup run --mode realtime --no-sim --ros2-control rig`` (the installed script), recorded;
    its bag report's JSON."""
    args = [
        *("--mode", "realtime", "--no-sim", "--ros2-control", str(rig)),
        *("--duration", str(duration), "--quiet", "--run-dir", str(tmp_path / "run")),
        *("--bag", str(tmp_path / "bag"), *extra),
    ]
    return safety.completed_run(args, env, tmp_path / "run")[1]


def test_a_best_effort_joint_states_relay_is_tracked(
    ros_processes: ProcessGroup, ros_probe: RosProbe, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """/joint_states published best effort (a relay; the broadcaster's reliable is the other test's):
    the default map subscribes best effort, so the loop tracks; its subscription is best effort."""
    report, _ = _standin(ros_processes, tmp_path, "--joint-states-qos", "best_effort")
    qos: list[Any] = []

    def watch() -> None:
        qos.extend(_reliability(ros_probe, "/joint_states", "ros2_control_adapter", timeout=120.0))

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    metrics = _run(tmp_path, ros_env, _rig_map(tmp_path), 4.0)
    watcher.join(timeout=5.0)
    standin = _stop(ros_processes, report)
    assert qos == [ReliabilityPolicy.BEST_EFFORT], qos
    # A subscription that does not match the relay gets nothing: no tracking, no commands.
    assert metrics["metrics"]["rms_error_m"] < 2e-3, metrics["metrics"]
    assert metrics["totals"]["rejected_total"] == 0
    assert standin["commands"] > 2000, standin


def test_limit_is_entered_and_left_on_a_ros2_control_rig(
    ros_processes: ProcessGroup, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """The rig's URDF (``--urdf``, on robot_description) with a velocity limit the Chen reference
    exceeds (0.5 m/s; it peaks near 0.8): the controller enters LIMIT from the rig's samples and leaves
    it by itself, as the bag's report shows."""
    text = URDF.read_text(encoding="utf-8")
    assert 'velocity="2.0"' in text
    urdf = tmp_path / "rig.urdf"
    urdf.write_text(text.replace('velocity="2.0"', 'velocity="0.5"'), encoding="utf-8")
    report = _standin(ros_processes, tmp_path)[0]
    metrics = _run(tmp_path, ros_env, _rig_map(tmp_path), 6.0, "--urdf", str(urdf))
    standin = _stop(ros_processes, report)
    assert standin["commands"] > 2000, standin
    safety.assert_limit_entered_and_left(metrics)
