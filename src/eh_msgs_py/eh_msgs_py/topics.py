"""Topic names, message types, units and rates of the EH tracking loop.

This module is the single definition of every topic of the stack: nodes,
the recorder, the bag tools and a hardware driver take names and types from
here. Names are relative (the nodes create them so; the namespace is the
node's, set by ``--ros-args -r __ns:=/eh``, launch ``namespace`` or
``PushRosNamespace``; eh-bringup and the launch file push ``/eh``) except
``/clock`` and ``/diagnostics``, which are global by ROS convention.
:meth:`Topic.resolve` gives the full name under a namespace, for tools
outside the nodes (probes, bags).

Message encodings (standard common_interfaces types only):

- ``joint_states`` sensor_msgs/msg/JointState, ``name=['piston']``,
  ``position=[x1]`` [m], ``velocity=[x2]`` [m/s]; published by the plant
  (simulator or hardware driver).
- ``load_pressure`` sensor_msgs/msg/FluidPressure, ``fluid_pressure = x3``
  [Pa], the *differential* load pressure P_L (may be negative);
  ``variance`` [Pa^2], 0 if unknown.
- ``spool`` sensor_msgs/msg/JointState, ``name=['spool']``,
  ``position=[x4]`` [m], ``velocity=[x5]`` [m/s] (velocity optional: empty
  when the driver does not measure it).
- ``servovalve_command`` sensor_msgs/msg/JointState,
  ``name=['servovalve']``, ``effort=[u]`` [-], the servovalve input u of
  the paper; ``header.stamp`` is the stamp of the measurement it answers.
- ``reference`` sensor_msgs/msg/JointState,
  ``name=['r', 'r_d1', 'r_d2', 'r_d3', 'r_d4']``, ``position`` the reference
  piston position [m] and its first to fourth time derivatives [m/s^k].
- ``estop`` std_msgs/msg/Bool, ``data`` true = e-stop engaged; published by the
  operator's panel (any process) reliable and transient local
  (:data:`eh_msgs_py.qos.ESTOP_QOS`), on every change and at start; the
  controller latches it (docs/contract.md, "E-stop").
- ``/diagnostics`` diagnostic_msgs/msg/DiagnosticArray.
- ``/clock`` rosgraph_msgs/msg/Clock (lockstep simulation only).
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_NAMESPACE = "/eh"
"""The namespace eh-bringup and the launch file push (the topics' home: /eh/joint_states ...)."""
TIME_MODES = ("lockstep", "realtime")
"""The loop's time modes: the simulator owns sim time and steps on each command, or steady-clock timers."""
CONTROL_RATE_HZ = 1000.0
CONTROL_PERIOD_S = 1.0 / CONTROL_RATE_HZ

PISTON_JOINT = "piston"
SPOOL_JOINT = "spool"
SERVOVALVE_JOINT = "servovalve"
REFERENCE_NAMES = ("r", "r_d1", "r_d2", "r_d3", "r_d4")


@dataclass(frozen=True)
class Topic:
    """One topic of the contract: relative name, ROS type, rate, meaning."""

    name: str
    type_name: str
    rate_hz: float
    publisher: str
    description: str

    def resolve(self, namespace: str = DEFAULT_NAMESPACE) -> str:
        """Fully qualified topic name under ``namespace`` (global names unchanged)."""
        if self.name.startswith("/"):
            return self.name
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
        return f"{ns}/{self.name}"


JOINT_STATES = Topic(
    "joint_states",
    "sensor_msgs/msg/JointState",
    CONTROL_RATE_HZ,
    "plant",
    "piston position x1 [m] and velocity x2 [m/s]",
)
LOAD_PRESSURE = Topic(
    "load_pressure",
    "sensor_msgs/msg/FluidPressure",
    CONTROL_RATE_HZ,
    "plant",
    "differential load pressure x3 [Pa]",
)
SPOOL = Topic(
    "spool",
    "sensor_msgs/msg/JointState",
    CONTROL_RATE_HZ,
    "plant",
    "servovalve spool position x4 [m] (and velocity x5 [m/s] if measured)",
)
SERVOVALVE_COMMAND = Topic(
    "servovalve_command",
    "sensor_msgs/msg/JointState",
    CONTROL_RATE_HZ,
    "controller",
    "servovalve input u [-] in effort[0]",
)
REFERENCE = Topic(
    "reference",
    "sensor_msgs/msg/JointState",
    CONTROL_RATE_HZ,
    "reference",
    "reference r [m] and derivatives r_d1..r_d4 [m/s^k] in position[]",
)
DIAGNOSTICS = Topic(
    "/diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    10.0,
    "every node",
    "health and loop statistics",
)
CLOCK = Topic(
    "/clock",
    "rosgraph_msgs/msg/Clock",
    CONTROL_RATE_HZ,
    "plant simulator (lockstep mode)",
    "simulation time",
)

ESTOP = Topic(
    "estop",
    "std_msgs/msg/Bool",
    0.0,
    "operator's panel",
    "e-stop: true = engaged (latched by the controller until ~/reset_estop)",
)
"""Event-driven (rate 0: on change), transient local; not in :data:`ALL_TOPICS` (the 1 kHz loop's and the
bags' of before), recorded as part of :data:`RECORDED_TOPICS`."""

SENSOR_TOPICS = (JOINT_STATES, LOAD_PRESSURE, SPOOL)
ALL_TOPICS = (JOINT_STATES, LOAD_PRESSURE, SPOOL, SERVOVALVE_COMMAND, REFERENCE, DIAGNOSTICS, CLOCK)
RECORDED_TOPICS = (*ALL_TOPICS, ESTOP)
"""What the recorder records (/clock only when asked): the loop's topics and the e-stop."""
