"""The map of a ros2_control rig onto the contract: the ``--ros2-control FILE`` of the loop.

A rig that runs ros2_control publishes its state as joint_state_broadcaster does (one
sensor_msgs/JointState on ``/joint_states`` with every joint of the machine, in the broadcaster's
order, position / velocity / effort) and takes commands through forward_command_controller
(std_msgs/Float64MultiArray on ``/<controller>/commands``, one value per joint it commands) or
through a topic-based system (topic_based_hardware_interfaces' JointStateTopicSystem: a JointState
command topic). FILE (YAML) says where the loop's inputs are in that stream and where its command
goes; every key is optional:

=====================  ====================================  =====================================
key                    default                               meaning
=====================  ====================================  =====================================
joint_states_topic     ``/joint_states``                     the broadcaster's topic
joint_states_qos       ``best_effort``                       ``best_effort`` (matches a reliable
                                                             broadcaster and a best-effort relay)
                                                             or ``reliable``
piston_joint           ``piston``                            position x1 [m], velocity x2 [m/s]
                                                             (absent or empty: estimated), effort
                                                             the load force [N]
spool_joint            ``spool``                             position x4 [m], velocity x5 [m/s]
                                                             (absent or empty: none)
pressure               ``effort``                            ``effort``: P_L = effort / piston
                                                             area; else the name of a
                                                             sensor_msgs/FluidPressure topic [Pa]
piston_area            (from ``plant_file``)                 [m^2], for ``pressure: effort``
plant_file             (eh_plant_sim's plant.yaml)           plant YAML whose piston_area is used
command_topic          ``/valve_controller/commands``        where the command u [-] goes
command_type           ``Float64MultiArray``                 ``Float64MultiArray`` (data = [u]) or
                                                             ``JointState``
command_joint          ``servovalve``                        JointState: the joint's name
command_field          ``position``                          JointState: position, velocity or
                                                             effort
=====================  ====================================  =====================================

Pure: no rclpy (the bringup validates FILE before it starts anything, the recorder records the
rig's topics from it). A bad FILE is a :class:`ParameterError` of one line naming the file and key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from eh_msgs_py.params import ParameterError

COMMAND_TYPES = {
    "Float64MultiArray": "std_msgs/msg/Float64MultiArray",
    "JointState": "sensor_msgs/msg/JointState",
}
"""``command_type`` -> the ROS type of the command topic."""
COMMAND_FIELDS = ("position", "velocity", "effort")
QOS_CHOICES = ("best_effort", "reliable")
PRESSURE_FROM_EFFORT = "effort"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
FLUID_PRESSURE_TYPE = "sensor_msgs/msg/FluidPressure"


@dataclass(frozen=True)
class Ros2ControlMap:
    """Where the loop's inputs and its command are on a ros2_control rig (see the module docstring)."""

    joint_states_topic: str = "/joint_states"
    joint_states_qos: str = "best_effort"
    piston_joint: str = "piston"
    spool_joint: str = "spool"
    pressure: str = PRESSURE_FROM_EFFORT
    piston_area: float | None = None
    plant_file: str = ""
    command_topic: str = "/valve_controller/commands"
    command_type: str = "Float64MultiArray"
    command_joint: str = "servovalve"
    command_field: str = "position"

    @property
    def pressure_topic(self) -> str | None:
        """The FluidPressure topic, or None when the load pressure is the piston's effort / area."""
        return None if self.pressure == PRESSURE_FROM_EFFORT else self.pressure

    def rig_topics(self) -> list[tuple[str, str]]:
        """(name, ROS type) of the rig's topics the loop reads and writes (the recorder records them)."""
        found = [(self.joint_states_topic, JOINT_STATE_TYPE)]
        if self.pressure_topic is not None:
            found.append((self.pressure_topic, FLUID_PRESSURE_TYPE))
        found.append((self.command_topic, COMMAND_TYPES[self.command_type]))
        return found


def _check_topic(key: str, value: str) -> None:
    # rcl's rules, the common part: letters, digits, _ and / (a relative name resolves in the namespace).
    body = value.lstrip("/").replace("/", "").replace("_", "")
    if not value or not body.isalnum() or not body.isascii() or "//" in value or value.endswith("/"):
        raise ParameterError(f"{key}: {value!r} is not a valid topic name")
    if value.lstrip("/")[0].isdigit():
        raise ParameterError(f"{key}: {value!r} is not a valid topic name (starts with a digit)")


def parse_map(data: Any, source: str = "ros2_control map") -> Ros2ControlMap:
    """A :class:`Ros2ControlMap` from a mapping (the YAML's); ParameterError naming ``source`` and the key."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParameterError(f"{source}: expected a mapping of keys (joint_states_topic, piston_joint, ...)")
    known = {f.name for f in fields(Ros2ControlMap)}
    for key in data:
        if key not in known:
            raise ParameterError(f"{source}: unknown key {key!r} (known: {', '.join(sorted(known))})")
    values: dict[str, Any] = {}
    try:
        for key, value in data.items():
            if key == "piston_area":
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ParameterError(f"piston_area: {value!r} is not a number [m^2]")
                if not (math.isfinite(value) and value > 0.0):
                    raise ParameterError(f"piston_area: {value!r} must be a positive area [m^2]")
                values[key] = float(value)
            elif not isinstance(value, str):
                raise ParameterError(f"{key}: {value!r} is not a string")
            else:
                values[key] = value
        result = Ros2ControlMap(**values)
        for key in ("joint_states_topic", "command_topic"):
            _check_topic(key, getattr(result, key))
        if result.pressure_topic is not None:
            _check_topic("pressure", result.pressure)
        if result.joint_states_qos not in QOS_CHOICES:
            raise ParameterError(
                f"joint_states_qos: {result.joint_states_qos!r} is not one of {', '.join(QOS_CHOICES)}"
            )
        if result.command_type not in COMMAND_TYPES:
            raise ParameterError(
                f"command_type: {result.command_type!r} is not one of {', '.join(COMMAND_TYPES)}"
            )
        if result.command_field not in COMMAND_FIELDS:
            raise ParameterError(
                f"command_field: {result.command_field!r} is not one of {', '.join(COMMAND_FIELDS)}"
            )
        for key in ("piston_joint", "spool_joint", "command_joint"):
            if not getattr(result, key).strip():
                raise ParameterError(f"{key}: empty")
        if result.piston_joint == result.spool_joint:
            raise ParameterError(f"piston_joint and spool_joint are both {result.piston_joint!r}")
        if result.pressure_topic is not None and result.pressure_topic == result.joint_states_topic:
            raise ParameterError("pressure: the FluidPressure topic cannot be the joint_states_topic")
        if result.command_topic in (result.joint_states_topic, result.pressure_topic):
            raise ParameterError("command_topic: the same topic as an input")
        if result.pressure_topic is not None and (result.piston_area is not None or result.plant_file):
            raise ParameterError("piston_area, plant_file: used only with pressure: effort")
        if result.piston_area is not None and result.plant_file:
            raise ParameterError("piston_area and plant_file: give one of them")
    except ParameterError as err:
        raise ParameterError(f"{source}: {err}") from None
    return result


def load_map(path: str | Path) -> Ros2ControlMap:
    """The map in the YAML file ``path``; ParameterError of one line naming the file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ParameterError(f"{path}: cannot read ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise ParameterError(f"{path}: invalid YAML ({str(err).splitlines()[0]})") from None
    result = parse_map(data, str(path))
    if result.plant_file and not Path(result.plant_file).is_file():
        raise ParameterError(f"{path}: plant_file: {result.plant_file} is not a file")
    return result
