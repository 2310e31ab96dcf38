"""The loop on a rig that runs ros2_control (issue 30).

- the map FILE (eh_msgs_py.ros2_control): defaults, and a bad FILE refused before anything starts
  (``eh-bringup run --ros2-control``: one line, exit 2);
- the shipped example files: the URDF through urdfdom-py (urdf_parser_py), the controller manager's
  YAML against the parameters ros2_controllers documents, the launch files parsed;
- end to end: the stand-in rig (``python -m eh_bringup.rig_standin``, its own process: /joint_states as
  joint_state_broadcaster publishes it, joints in its own order with an extra one, effort the load
  force; commands as forward_command_controller or a JointState topic takes them) driven by the
  installed ``eh-bringup run --mode realtime --no-sim --ros2-control FILE``: it tracks, the bag holds
  what came in and what went out, and when /joint_states stops the safe command [0.0] comes, then
  the loop recovers. Real-time runs of a few seconds: run them under ``flock /tmp/eh-rt.lock``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml
from helpers.launch import launched
from rosbags.highlevel import AnyReader
from urdf_parser_py import urdf  # type: ignore[import-untyped]

from eh_bringup.bringup import process_set
from eh_bringup.processes import ProcessGroup
from eh_msgs_py.params import ParameterError
from eh_msgs_py.ros2_control import Ros2ControlMap, load_map, parse_map

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "src" / "eh_bringup" / "ros2_control"
BIN = Path(sys.executable).parent

JOINT_STATE_BROADCASTER_PARAMETERS = frozenset(
    {
        "use_local_topics",
        "joints",
        "extra_joints",
        "interfaces",
        "map_interface_to_joint_state",
        "use_urdf_to_filter",
        "frame_id",
        "publish_dynamic_joint_states",
    }
)
"""ros-controls/ros2_controllers, branch jazzy (ed360c9), joint_state_broadcaster/src/
joint_state_broadcaster_parameters.yaml: its top-level parameters."""
FORWARD_COMMAND_CONTROLLER_PARAMETERS = frozenset({"joints", "interface_name"})
"""The same repository, forward_command_controller/src/forward_command_controller_parameters.yaml."""
CONTROLLER_MANAGER_PARAMETERS = frozenset(
    {
        "update_rate",
        "enforce_command_limits",
        "handle_exceptions",
        "hardware_components_initial_state",
        "defaults",
        "diagnostics",
        "overruns",
    }
)
"""ros-controls/ros2_control, branch jazzy (9ffbf97),
controller_manager/src/controller_manager_parameters.yaml; besides them ``<controller_name>.type``
(controller_manager/doc/userdoc.rst)."""
CONTROLLER_TYPES = {
    "joint_state_broadcaster/JointStateBroadcaster",
    "forward_command_controller/ForwardCommandController",
}
"""The plugin names of their plugin XML files (joint_state_plugin.xml, forward_command_plugin.xml)."""


# --- the map ------------------------------------------------------------------------------------


def test_the_map_defaults_are_the_issue_s() -> None:
    mapping = parse_map({})
    assert mapping == Ros2ControlMap()
    assert (mapping.joint_states_topic, mapping.piston_joint, mapping.spool_joint) == (
        "/joint_states",
        "piston",
        "spool",
    )
    assert mapping.pressure_topic is None
    assert (mapping.command_topic, mapping.command_type) == (
        "/valve_controller/commands",
        "Float64MultiArray",
    )
    assert mapping.rig_topics() == [
        ("/joint_states", "sensor_msgs/msg/JointState"),
        ("/valve_controller/commands", "std_msgs/msg/Float64MultiArray"),
    ]
    topic = parse_map({"pressure": "/rig/load_pressure", "command_type": "JointState"})
    assert topic.pressure_topic == "/rig/load_pressure"
    assert ("/rig/load_pressure", "sensor_msgs/msg/FluidPressure") in topic.rig_topics()


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        ({"command_typ": "JointState"}, "unknown key 'command_typ'"),
        ({"command_type": "Float32MultiArray"}, "command_type: 'Float32MultiArray' is not one of"),
        ({"command_field": "torque"}, "command_field: 'torque' is not one of"),
        ({"joint_states_qos": "fast"}, "joint_states_qos"),
        ({"piston_joint": "spool"}, "piston_joint and spool_joint are both 'spool'"),
        ({"joint_states_topic": "joint states"}, "not a valid topic name"),
        ({"piston_area": -1.0}, "piston_area: -1.0 must be a positive area"),
        ({"piston_area": "big"}, "piston_area: 'big' is not a number"),
        ({"pressure": "/p", "piston_area": 1e-4}, "used only with pressure: effort"),
        ({"command_topic": "/joint_states"}, "command_topic: the same topic as an input"),
        ([1, 2], "expected a mapping"),
    ],
)
def test_a_bad_map_is_refused_with_its_reason(data: Any, reason: str) -> None:
    with pytest.raises(ParameterError, match=None) as caught:
        parse_map(data, "rig.yaml")
    assert str(caught.value).startswith("rig.yaml: ")
    assert reason in str(caught.value)
    assert "\n" not in str(caught.value)


def _bringup(*args: str, env: dict[str, str] | None = None, timeout: float = 60.0) -> Any:
    return subprocess.run(
        [str(BIN / "eh-bringup"), "run", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )


@pytest.mark.parametrize(
    ("content", "extra", "reason"),
    [
        ("command_type: Float32MultiArray\n", ("--mode", "realtime", "--no-sim"), "command_type"),
        ("piston_joint: [a\n", ("--mode", "realtime", "--no-sim"), "invalid YAML"),
        ("{}\n", ("--mode", "realtime"), "needs --mode realtime --no-sim"),
        ("{}\n", ("--no-sim",), "needs --mode realtime --no-sim"),
    ],
)
def test_eh_bringup_refuses_a_bad_ros2_control_run_before_starting(
    tmp_path: Path, content: str, extra: tuple[str, ...], reason: str
) -> None:
    rig = tmp_path / "rig.yaml"
    rig.write_text(content, encoding="utf-8")
    run_dir = tmp_path / "run"
    done = _bringup(*extra, "--ros2-control", str(rig), "--run-dir", str(run_dir), "--no-record")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert reason in lines[0], done.stderr
    assert not run_dir.exists()  # nothing started


def test_a_missing_map_file_is_one_line() -> None:
    with pytest.raises(ParameterError, match="cannot read"):
        load_map("/no/such/rig.yaml")


# --- the shipped example files ----------------------------------------------------------------------


def test_the_example_urdf_parses_and_has_the_rig_s_joints_and_interfaces() -> None:
    text = (EXAMPLES / "eh_rig.urdf").read_text(encoding="utf-8")
    robot = urdf.URDF.from_xml_string(text)
    joints = {joint.name: joint for joint in robot.joints}
    for name in ("piston", "spool", "servovalve"):
        assert joints[name].type == "prismatic", name
        assert joints[name].limit.lower < 0.0 < joints[name].limit.upper
    # urdfdom-py leaves <ros2_control> alone: read as ros2_control's resource manager does.
    tag = ET.fromstring(text).find("ros2_control")
    assert tag is not None
    assert tag.get("type") == "system"
    assert tag.findtext("hardware/plugin") == "mock_components/GenericSystem"
    interfaces = {
        joint.get("name"): (
            {i.get("name") for i in joint.findall("state_interface")},
            {i.get("name") for i in joint.findall("command_interface")},
        )
        for joint in tag.findall("joint")
    }
    # Every joint of the tag is a URDF joint (the controller manager requires it).
    assert set(interfaces) <= set(joints)
    assert interfaces["piston"][0] == {"position", "velocity", "effort"}
    assert interfaces["spool"][0] >= {"position", "velocity"}
    assert "position" in interfaces["servovalve"][1]


def test_the_example_controllers_use_documented_parameters_only() -> None:
    config = yaml.safe_load((EXAMPLES / "controllers.yaml").read_text(encoding="utf-8"))
    manager = config["controller_manager"]["ros__parameters"]
    assert manager["update_rate"] == 1000
    controllers = {k: v for k, v in manager.items() if isinstance(v, dict)}
    assert set(manager) - set(controllers) <= CONTROLLER_MANAGER_PARAMETERS
    assert {name: c["type"] for name, c in controllers.items()} == {
        "joint_state_broadcaster": "joint_state_broadcaster/JointStateBroadcaster",
        "valve_controller": "forward_command_controller/ForwardCommandController",
    }
    assert {c["type"] for c in controllers.values()} <= CONTROLLER_TYPES
    assert set(config["joint_state_broadcaster"]["ros__parameters"]) <= JOINT_STATE_BROADCASTER_PARAMETERS
    valve = config["valve_controller"]["ros__parameters"]
    assert set(valve) <= FORWARD_COMMAND_CONTROLLER_PARAMETERS
    assert set(valve) == FORWARD_COMMAND_CONTROLLER_PARAMETERS  # both required (not_empty)
    # One joint, so data = [u]; an interface the URDF gives it.
    assert valve["joints"] == ["servovalve"]
    assert valve["interface_name"] == "position"
    mapping = load_map(EXAMPLES / "eh_rig_map.yaml")
    assert mapping.command_topic == "/valve_controller/commands"
    assert mapping.command_type == "Float64MultiArray"


def test_the_loop_launch_file_passes_the_map_to_the_container_and_the_recorder(tmp_path: Path) -> None:
    rig = EXAMPLES / "eh_rig_map.yaml"
    nodes = launched({"use_sim": "false", "ros2_control": str(rig)})
    container = next(n for n in nodes if n[1] == "container")
    assert container[2].split() == ["--nodes", "controller,reference", "--ros2-control", str(rig)]
    # The processes eh-bringup starts for the same run.
    bringup = process_set(simulator=False, record=True, mode="realtime", ros2_control=rig)
    assert [" ".join(p.args) for p in bringup if p.executable == "container"] == [container[2]]
    without = next(n for n in launched({"use_sim": "false"}) if n[1] == "container")
    assert "--ros2-control" not in without[2]
    root = ET.parse(ROOT / "src" / "eh_bringup" / "launch" / "eh_loop.launch.xml").getroot()
    recorder = next(n for n in root.iter("node") if n.get("exec") == "recorder_node")
    param = next(p for p in recorder.iter("param") if p.get("name") == "ros2_control_file")
    assert param.get("value") == "$(var ros2_control)"
    assert param.get("type") == "str"


def test_the_example_rig_launch_file_starts_the_controller_manager_and_the_loop() -> None:
    root = ET.parse(EXAMPLES / "eh_rig.launch.xml").getroot()
    nodes = {(n.get("pkg"), n.get("exec")): n for n in root.iter("node")}
    assert set(nodes) == {
        ("robot_state_publisher", "robot_state_publisher"),
        ("controller_manager", "ros2_control_node"),
        ("controller_manager", "spawner"),
    }
    assert nodes["controller_manager", "spawner"].get("args", "").split()[:2] == [
        "joint_state_broadcaster",
        "valve_controller",
    ]
    defaults = {a.get("name"): a.get("default", "") for a in root.iter("arg")}
    for name in ("urdf", "controllers", "map"):
        path = Path(defaults[name].replace("$(find-pkg-share eh_bringup)", str(ROOT / "src" / "eh_bringup")))
        assert path.is_file(), name
    include = root.find("include")
    assert include is not None
    assert include.get("file", "").endswith("/launch/eh_loop.launch.xml")
    args = {a.get("name"): a.get("value") for a in include.iter("arg")}
    assert args["use_sim"] == "false"
    assert args["ros2_control"] == "$(var map)"
    description = nodes["robot_state_publisher", "robot_state_publisher"].find("param")
    assert description is not None
    assert description.get("type") == "str"


# --- end to end through the stand-in ---------------------------------------------------------------


def _standin(group: ProcessGroup, tmp_path: Path, *args: str) -> Path:
    report = tmp_path / "standin.json"
    argv = [sys.executable, "-m", "eh_bringup.rig_standin", "--duration", "120", "--report", str(report)]
    group.start("rig_standin", [*argv, *args])
    return report


def _run_loop(tmp_path: Path, env: dict[str, str], rig: dict[str, Any], duration: float) -> tuple[Any, Path]:
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(rig), encoding="utf-8")
    bag = tmp_path / "bag"
    done = _bringup(
        "--mode",
        "realtime",
        "--no-sim",
        "--ros2-control",
        str(path),
        "--duration",
        str(duration),
        "--run-dir",
        str(tmp_path / "run"),
        "--bag",
        str(bag),
        "--quiet",
        env=env,
        timeout=180.0,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return done, bag


def _bag_topics(bag: Path) -> dict[str, int]:
    with AnyReader([bag]) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def _stop(group: ProcessGroup, report: Path) -> dict[str, Any]:
    group.stop_all()
    data: dict[str, Any] = json.loads(report.read_text(encoding="utf-8"))
    return data


@pytest.mark.ros
@pytest.mark.slow
def test_a_forward_command_controller_rig_is_tracked_and_recorded(
    ros_processes: ProcessGroup, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Float64MultiArray commands, P_L from the piston's effort, the broadcaster's order with an extra
    joint (boom_swing, spool, piston)."""
    report = _standin(ros_processes, tmp_path)
    _, bag = _run_loop(tmp_path, ros_env, {}, 4.0)
    standin = _stop(ros_processes, report)
    metrics = json.loads((tmp_path / "run" / "report" / "report.json").read_text(encoding="utf-8"))
    # Tracking through the rig's topics: a joint taken from the wrong place, the pressure unscaled or
    # the command lost gives no tracking (tens of mm or rejected samples).
    assert metrics["metrics"]["rms_error_m"] < 2e-3, metrics["metrics"]
    assert metrics["totals"]["rejected_total"] == 0
    # The rig took the loop's commands, about one a period.
    assert standin["commands"] > 2000, standin
    counts = _bag_topics(bag)
    # What came in and what went out, and the contract's topics for the tools.
    for topic in ("/joint_states", "/valve_controller/commands", "/eh/joint_states", "/eh/load_pressure"):
        assert counts.get(topic, 0) > 2000, (topic, counts)
    # Every command on both, give or take what the recorder (a process of its own here, not in the
    # container) misses: the last one at the shutdown (4653 against 4652 once), in a fresh-clone CI run
    # 10 of 3070 (0.3 %), in a fresh clone of 2026-12-22 26 of 3512 (0.7 %). A command not forwarded, or
    # a topic not recorded, is thousands off: at most 5 %.
    sent = counts["/eh/servovalve_command"]
    assert abs(sent - counts["/valve_controller/commands"]) <= max(1, 0.05 * sent), counts


@pytest.mark.ros
@pytest.mark.slow
def test_a_joint_state_command_rig_gets_the_safe_command_when_joint_states_stop_and_recovers(
    ros_processes: ProcessGroup, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """JointState commands (effort of joint 'valve'), P_L from a FluidPressure topic, no piston velocity
    sensor (NaN, as joint_state_broadcaster fills a missing interface); /joint_states stops for 0.3 s."""
    report = _standin(
        ros_processes,
        tmp_path,
        "--command-type",
        "JointState",
        "--command-joint",
        "valve",
        "--command-field",
        "effort",
        "--command-topic",
        "/rig/valve_command",
        "--pressure-topic",
        "/rig/load_pressure",
        "--no-piston-velocity",
        "--pause-at",
        "2",
        "--pause-for",
        "0.3",
        "--pause-every",
        "100",
    )
    rig = {
        "command_type": "JointState",
        "command_joint": "valve",
        "command_field": "effort",
        "command_topic": "/rig/valve_command",
        "pressure": "/rig/load_pressure",
        "joint_states_qos": "reliable",
    }
    _, bag = _run_loop(tmp_path, ros_env, rig, 5.0)
    standin = _stop(ros_processes, report)
    counts = _bag_topics(bag)
    assert counts.get("/rig/load_pressure", 0) > 2000
    assert counts.get("/rig/valve_command", 0) > 2000
    delays = standin["safe_delays_ms"]
    # One pause, 2 s after the loop's first command.
    assert len(delays) == 1, standin
    assert standin["unanswered_pauses"] == 0, standin
    assert delays[0] < 50.0, delays  # the watchdog's 10 ms plus transport; never just the rig's timeout
    metrics = json.loads((tmp_path / "run" / "report" / "report.json").read_text(encoding="utf-8"))
    events = [(e["level"], e["message"]) for e in metrics["watchdog_events"]]
    stale = [i for i, (_, message) in enumerate(events) if "joint_states stale" in message]
    assert stale, events
    # Recovered: tracking again after the pause.
    assert ("OK", "tracking") in events[stale[0] :], events
    assert metrics["metrics"]["rms_error_m"] < 5e-3, metrics["metrics"]
