"""QoS profiles of the contract.

Control-loop topics are RELIABLE, VOLATILE, KEEP_LAST: reliable so that in
lockstep mode no step is lost, a shallow history so that a slow subscriber
gets the newest sample rather than a backlog (the controller only ever uses
the latest one). /diagnostics follows the ROS default; /clock uses the
ROS clock QoS (best effort would lose steps in lockstep mode, so it is
reliable here and the simulator publishes it with the same profile).

Sensor subscriptions in real time (:func:`sensor_subscription_qos`) are
BEST_EFFORT: a best-effort reader matches both reliable and best-effort
writers, so a driver that publishes its sensors with SensorDataQoS (best
effort, as many do) is heard as well as the simulator's reliable
publishers; a lost sample is simply replaced by the next one (the
controller uses the newest). Lockstep stays RELIABLE end to end: a lost
sample would stall or skip a step.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

CONTROL_DEPTH = 10

CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=CONTROL_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

SENSOR_REALTIME_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=CONTROL_DEPTH,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""Real-time subscriptions to the sensor topics: matches reliable and best-effort (SensorDataQoS) drivers."""


def sensor_subscription_qos(mode: str) -> QoSProfile:
    """QoS of a subscription to the sensor topics (joint_states, load_pressure, spool) in ``mode``:
    best effort in ``realtime`` (any driver matches), reliable in ``lockstep``."""
    return SENSOR_REALTIME_QOS if mode == "realtime" else CONTROL_QOS


def command_subscription_qos(mode: str) -> QoSProfile:
    """QoS of a subscription to ``servovalve_command`` (the simulator's, a driver's) in ``mode``.

    Real time: best effort. A reliable reader delivers in order, so one datagram lost between
    processes holds back every newer command until the writer's repair (measured: the simulator as a
    driver in its own process went without commands for 100 ms, ``command_timeouts_total``, several
    times in 10 s on a loaded host); a valve wants the newest command, never a late old one. The
    controller's reliable writer matches it. Lockstep: reliable (every step must arrive).
    """
    return SENSOR_REALTIME_QOS if mode == "realtime" else CONTROL_QOS


DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=CONTROL_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

VIEW_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=CONTROL_DEPTH,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""The decimated views (eh_msgs_py.views): best effort, so that no reader (eh-live, a bridge, a tool) can
ever hold the loop's writer back; a lost view message is replaced by the next one."""

ESTOP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""``estop`` (std_msgs/Bool): reliable and transient local, depth 1. The panel's newest state reaches a
controller that (re)subscribes later (a restart, a configure); both sides must use it (a volatile reader
matches too but gets no history; a volatile writer leaves a late reader without the state)."""

ROBOT_DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""``robot_description`` (std_msgs/String): latched, as robot_state_publisher publishes it and
ros2_control's controller manager subscribes to it: a subscriber that comes later still gets the URDF."""
