"""The envelope as a user meets it: eh-bringup with a URDF, real processes over real DDS (issue 29).

- the URDF is read from the ``robot_description`` topic, published latched by another process
  (``robot_description_publisher``, started by ``eh-bringup run --urdf``);
- a reference profile whose bound leaves the soft limits is refused before anything starts (exit 2);
- a run whose piston goes faster than the URDF's velocity limit enters LIMIT and leaves it by itself,
  as /diagnostics and the bag's report show, in lockstep (the container's cycle) and in real time with
  the simulator as a separate driver (the controller stepping on each sensor sample); the
  simulator's end stops come from the same URDF.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from helpers import RosProbe, safety, wait_until
from std_msgs.msg import String

from eh_bag.bagread import load_run
from eh_bringup.bringup import CONTROLLER, RunOptions, build_params
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import DIAGNOSTICS_QOS, ROBOT_DESCRIPTION_QOS

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "src" / "eh_bringup" / "urdf" / "eh_rig.urdf"
BIN = Path(sys.executable).parent


def _urdf(tmp_path: Path, old: str, new: str) -> Path:
    text = URDF.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "rig.urdf"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_a_reference_beyond_the_soft_limits_is_refused_before_the_start(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    urdf = _urdf(tmp_path, 'soft_upper_limit="0.070"', 'soft_upper_limit="0.005"')
    done = subprocess.run(
        [
            str(BIN / "eh-bringup"),
            "run",
            "--urdf",
            str(urdf),
            "--reference",
            "sine",
            "--run-dir",
            str(tmp_path),
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert "reference sine: reaches [-0.01, 0.01] m, outside the soft limits [-0.07, 0.005] m" in lines[0]
    assert not (tmp_path / "container.log").exists(), "nothing may start"


@pytest.mark.parametrize(
    ("mode", "layout"),
    [
        ("lockstep", "composed"),  # the container's cycle, lockstep
        ("realtime", "driver"),  # timing sensor, the simulator as a driver in its own process
    ],
)
def test_limit_is_entered_and_left_with_the_limits_from_the_robot_description_topic(
    tmp_path: Path, ros_env: dict[str, str], mode: str, layout: str
) -> None:
    urdf = _urdf(tmp_path, 'velocity="2.0"', 'velocity="0.5"')  # the Chen reference peaks near 0.8 m/s
    text = urdf.read_text(encoding="utf-8").replace('upper="0.075"', 'upper="0.08"')
    urdf.write_text(text, encoding="utf-8")
    bag = tmp_path / "bag"
    args = [
        *("--mode", mode, "--layout", layout, "--duration", "6", "--quiet"),
        *("--urdf", str(urdf), "--run-dir", str(tmp_path / "run"), "--bag", str(bag)),
    ]
    done, report = safety.completed_run(args, ros_env, tmp_path / "run")
    envelope = safety.assert_limit_entered_and_left(report)
    assert envelope["limit_upper_m"] == 0.08
    # The simulator's end stops are the URDF's too.
    plant = [
        d.report for d in load_run(bag, progress=False).diagnostics if d.report.name == diag.PLANT_STATUS
    ]
    assert plant, "no simulator status in the bag"
    assert plant[-1].number("end_stop_upper_m") == 0.08
    assert "envelope (" in done.stdout
    assert "closest approach" in done.stdout


def test_the_controller_takes_its_limits_from_the_parameter_then_from_the_topic(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    """The robot_description parameter at configure; a URDF published later (latched, by this test's
    process) replaces it; a broken one on the topic is ignored. Seen on the controller's /diagnostics."""
    statuses = ros_probe.subscribe(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
    text = URDF.read_text(encoding="utf-8")
    params = build_params(
        RunOptions(
            mode="realtime",
            record=False,
            node_params={
                CONTROLLER.name: {"robot_description": text.replace('velocity="2.0"', 'velocity="0.7"')}
            },
        ),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    ros_processes.start(CONTROLLER.name, ros_argv(CONTROLLER.executable, [path]))

    def latest() -> diag.StatusReport | None:
        for msg in reversed(statuses.snapshot()[0]):
            for status in diag.parse_diagnostics(msg):
                if status.name == diag.CONTROLLER_STATUS:
                    return status
        return None

    def shows(velocity: float, source: str) -> bool:
        status = latest()
        return (
            status is not None
            and status.number("velocity_limit_m_s") == velocity
            and status.values.get(diag.KEY_LIMITS_SOURCE) == source
        )

    assert wait_until(lambda: shows(0.7, "robot_description parameter"), 60.0), latest()
    publisher = ros_probe.publisher(String, "/eh/robot_description", ROBOT_DESCRIPTION_QOS)
    publisher.publish(String(data=text.replace('velocity="2.0"', 'velocity="0.9"')))
    assert wait_until(lambda: shows(0.9, "robot_description topic"), 10.0), latest()
    publisher.publish(String(data=text.replace('type="prismatic"', 'type="revolute"')))
    time.sleep(1.0)
    assert shows(0.9, "robot_description topic"), "a broken URDF must leave the limits as they were"
    assert ros_processes[CONTROLLER.name].running()
