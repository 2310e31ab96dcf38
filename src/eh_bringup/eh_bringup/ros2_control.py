"""The loop on a ros2_control rig: an adapter between its topics and the controller's inputs.

``container --nodes reference,controller --ros2-control FILE`` (what ``eh-bringup run --mode
realtime --no-sim --ros2-control FILE`` and the launch file's ``ros2_control:=FILE`` start): the
rig's controller manager publishes ``/joint_states`` (joint_state_broadcaster: every joint of the
machine, its own order) and takes the valve command from ``/valve_controller/commands``
(forward_command_controller, std_msgs/Float64MultiArray ``data = [u]``) or a JointState command topic
(topic_based_hardware_interfaces' JointStateTopicSystem). FILE maps them
(:mod:`eh_msgs_py.ros2_control`).

:class:`Ros2ControlAdapter`, a node in the container beside the controller, on each ``/joint_states``
message: finds the piston and spool joints by name (any order, other joints ignored), builds the
contract's three sensor messages from them with the message's stamp (the load pressure P_L =
effort / piston area, or the newest message of a FluidPressure topic), publishes them on the
contract's topics (``/eh/joint_states``, ``/eh/load_pressure``, ``/eh/spool``: the recorder and the
tools see what the controller used) and hands them to the controller directly
(:meth:`ControllerNode.cycle_input`, the parsers, watchdog and law of every other input path; the
controller, built ``fed``, does not subscribe to those topics itself). Each command the controller
publishes on ``/eh/servovalve_command`` (the safe command ``[0.0]`` too) is sent to the rig's
command topic at once.

So everything a contract driver gets holds: the controller judges staleness by the arrival of the
handed-over messages (the adapter hands them over in the callback that took the rig's message),
sends the safe command when ``/joint_states`` stops (its 1 kHz fallback timer), recovers when it
resumes, and the lifecycle (inactive: no command) is the controller's. A FluidPressure topic's
sample is handed over, restamped with the piston sample's stamp, only when a new one arrived since
the previous ``/joint_states`` message (a pressure sensor that stops goes stale as a contract
topic would); the bag records the rig's own message on its topic.

A joint missing from the message, or an array without a value per joint, reaches the controller as
a rejected message (``unknown_name``, ``wrong_length``), as a contract driver's mistake would; a NaN
velocity (joint_state_broadcaster's fill for a joint without that state interface) counts as no
velocity sensor (the controller estimates x2).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64MultiArray

from eh_msgs_py import topics
from eh_msgs_py.cdr import (
    CdrError,
    FluidPressureView,
    JointStateView,
    decode_fluid_pressure,
    decode_joint_state,
    encode_fluid_pressure,
    encode_joint_state,
)
from eh_msgs_py.hosted import HostedNodeMixin
from eh_msgs_py.qos import CONTROL_QOS, SENSOR_REALTIME_QOS
from eh_msgs_py.ros2_control import Ros2ControlMap, load_map
from eh_msgs_py.samples import Command

if TYPE_CHECKING:
    from eh_controller.node import ControllerNode

NODE_NAME = "ros2_control_adapter"
COMMAND_FLUSH_TIMEOUT_S = 1.0
"""Longest wait at the end for the rig's command subscriber to acknowledge the last (safe) command [s]."""


def piston_area_of(mapping: Ros2ControlMap) -> float:
    """The piston area [m^2] P_L = effort / area uses: the map's, else the plant file's."""
    if mapping.piston_area is not None:
        return mapping.piston_area
    from eh_plant_sim.core.parameters import load_simulation_config  # noqa: PLC0415

    return float(load_simulation_config(mapping.plant_file or None).plant.piston_area)


def load(path: str | Path) -> tuple[Ros2ControlMap, float]:
    """The map of FILE and the piston area it gives (ParameterError of one line for a bad FILE)."""
    mapping = load_map(path)
    return mapping, piston_area_of(mapping)


def _velocity(values: tuple[float, ...], index: int, count: int) -> tuple[float, ...]:
    """The joint's velocity as the contract has it: one value, or none (absent or NaN)."""
    if len(values) != count:
        return values if values else ()
    value = values[index]
    return () if math.isnan(value) else (value,)


class Ros2ControlAdapter(Node, HostedNodeMixin):
    """The rig's ``/joint_states`` in, the contract's sensor messages to the controller, its commands
    out to the rig's command topic (module docstring)."""

    def __init__(self, mapping: Ros2ControlMap, piston_area: float, controller: ControllerNode) -> None:
        super().__init__(NODE_NAME)
        self.mapping = mapping
        self.piston_area = piston_area
        self.controller = controller
        self.received = 0
        """/joint_states messages taken."""
        self.forwarded = 0
        """Commands sent to the rig."""
        self._indices: dict[tuple[str, ...], tuple[int | None, int | None]] = {}
        self._pressure: bytes | None = None
        """A FluidPressure topic's newest message since the last /joint_states (None: no new one)."""
        qos = SENSOR_REALTIME_QOS if mapping.joint_states_qos == "best_effort" else CONTROL_QOS
        self.create_subscription(JointState, mapping.joint_states_topic, self._on_joint_states, qos, raw=True)
        if mapping.pressure_topic is not None:
            self.create_subscription(FluidPressure, mapping.pressure_topic, self._on_pressure, qos, raw=True)
        # The contract's sensor topics, for the recorder and the tools (the controller gets them directly).
        self._pub_piston = self.create_publisher(JointState, topics.JOINT_STATES.name, CONTROL_QOS)
        self._pub_pressure = self.create_publisher(FluidPressure, topics.LOAD_PRESSURE.name, CONTROL_QOS)
        self._pub_spool = self.create_publisher(JointState, topics.SPOOL.name, CONTROL_QOS)
        # forward_command_controller and JointStateTopicSystem subscribe reliable (SystemDefaultsQoS).
        if mapping.command_type == "Float64MultiArray":
            self._command: Any = Float64MultiArray()
            self._pub_command = self.create_publisher(Float64MultiArray, mapping.command_topic, CONTROL_QOS)
        else:
            self._command = JointState()
            self._command.name = [mapping.command_joint]
            self._pub_command = self.create_publisher(JointState, mapping.command_topic, CONTROL_QOS)
        controller.command_sink = self.send_command
        self.get_logger().info(
            f"ros2_control rig: {mapping.joint_states_topic} ({mapping.joint_states_qos}) joints "
            f"{mapping.piston_joint!r}, {mapping.spool_joint!r}; load pressure "
            + (
                f"= effort / {piston_area:g} m^2"
                if mapping.pressure_topic is None
                else f"from {mapping.pressure_topic}"
            )
            + f"; command {mapping.command_type} on {mapping.command_topic}"
        )

    def _find(self, names: tuple[str, ...]) -> tuple[int | None, int | None]:
        found = self._indices.get(names)
        if found is None:
            piston = names.index(self.mapping.piston_joint) if self.mapping.piston_joint in names else None
            spool = names.index(self.mapping.spool_joint) if self.mapping.spool_joint in names else None
            if len(self._indices) > 16:
                self._indices.clear()
            found = self._indices[names] = (piston, spool)
        return found

    def _on_pressure(self, raw: bytes) -> None:
        self._pressure = raw

    def _on_joint_states(self, raw: bytes) -> None:
        self.received += 1
        try:
            view = decode_joint_state(raw)
        except CdrError:
            # Undecodable: each of the three inputs rejects it as malformed.
            self._hand_over(raw, raw, raw)
            return
        names = view.name
        count = len(names)
        piston_index, spool_index = self._find(names)
        header = view.header
        position = view.position
        # A joint not in the message (or positions not one per joint): the rig's message itself, which
        # the parser rejects (unknown_name), as a contract driver's wrong message.
        piston: bytes = raw
        spool: bytes = raw
        if len(position) == count:
            if piston_index is not None:
                piston = encode_joint_state(
                    JointStateView(
                        header,
                        (topics.PISTON_JOINT,),
                        (position[piston_index],),
                        _velocity(view.velocity, piston_index, count),
                        (),
                    )
                )
            if spool_index is not None:
                spool = encode_joint_state(
                    JointStateView(
                        header,
                        (topics.SPOOL_JOINT,),
                        (position[spool_index],),
                        _velocity(view.velocity, spool_index, count),
                        (),
                    )
                )
        pressure: bytes | None
        if self.mapping.pressure_topic is None:
            effort = view.effort
            load = (
                effort[piston_index] / self.piston_area
                if piston_index is not None and len(effort) == count
                else math.nan  # rejected as non_finite: no load force for the piston
            )
            pressure = encode_fluid_pressure(FluidPressureView(header, load, 0.0))
        else:
            pressure = self._restamped_pressure(header)
        self._hand_over(piston, pressure, spool)

    def _restamped_pressure(self, header: Any) -> bytes | None:
        """The FluidPressure topic's new sample stamped with the piston sample's stamp (None: none new)."""
        raw, self._pressure = self._pressure, None
        if raw is None:
            return None
        try:
            sample = decode_fluid_pressure(raw)
        except CdrError:
            return raw  # rejected as malformed
        return encode_fluid_pressure(FluidPressureView(header, sample.fluid_pressure, sample.variance))

    def _hand_over(self, piston: bytes, pressure: bytes | None, spool: bytes) -> None:
        # The step (and the command to the rig) first, the contract topics for the recorder after it.
        self.controller.cycle_input(None, piston, pressure, spool)
        self._pub_piston.publish(piston)
        if pressure is not None:
            self._pub_pressure.publish(pressure)
        self._pub_spool.publish(spool)

    def send_command(self, command: Command) -> None:
        """The controller's command (its command_sink) to the rig's command topic."""
        message = self._command
        if self.mapping.command_type == "Float64MultiArray":
            message.data = [command.u]
        else:
            stamp = message.header.stamp
            total = round(command.stamp * 1e9)
            stamp.sec, stamp.nanosec = divmod(total, 1_000_000_000)
            setattr(message, self.mapping.command_field, [command.u])
        self._pub_command.publish(message)
        self.forwarded += 1

    def destroy_node(self) -> None:
        """The rig's command subscribers acknowledge the last command (the controller's safe command at
        its end), bounded, before the publisher goes."""
        self.controller.command_sink = None
        timeout = Duration(nanoseconds=round(COMMAND_FLUSH_TIMEOUT_S * 1e9))
        if not self._pub_command.wait_for_all_acked(timeout):
            self.get_logger().warning(f"{self.mapping.command_topic}: last commands not acknowledged in time")
        self.get_logger().info(
            f"{self.received} {self.mapping.joint_states_topic} messages taken, "
            f"{self.forwarded} commands sent to {self.mapping.command_topic}"
        )
        super().destroy_node()
