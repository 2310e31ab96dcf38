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

LOCKSTEP_DEPTH = 1000
"""Writer history of the loop's publishers in lockstep: 1 s of steps at 1 kHz."""


def publisher_qos(mode: str, base: QoSProfile = CONTROL_QOS) -> QoSProfile:
    """QoS of a loop publisher (sensors, /clock, reference, command) in time mode ``mode``.

    Real time: ``base`` (depth 10: a late reader gets the newest samples, not a backlog). Lockstep:
    the same with a history of :data:`LOCKSTEP_DEPTH`, so that a reliable reader that fell behind a
    loop running faster than real time (the recorder on a busy machine; the container's cycle runs
    at several times real time) gets every lost step retransmitted instead of a gap: measured, a 5 s
    composed lockstep run recorded 4605 of 5000 commands with depth 10 and all 5000 with depth 1000.
    Compatible with every reader (depth is not part of QoS matching).
    """
    if mode != "lockstep":
        return base
    return QoSProfile(
        history=base.history,
        depth=max(base.depth, LOCKSTEP_DEPTH),
        reliability=base.reliability,
        durability=base.durability,
    )
