"""QoS profiles of the contract.

Control-loop topics are RELIABLE, VOLATILE, KEEP_LAST: reliable so that in
lockstep mode no step is lost, a shallow history so that a slow subscriber
gets the newest sample rather than a backlog (the controller only ever uses
the latest one). /diagnostics follows the ROS default; /clock uses the
ROS clock QoS (best effort would lose steps in lockstep mode, so it is
reliable here and the simulator publishes it with the same profile).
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
