"""Synthetic publisher of every contract topic, for the recorder's tests and load benchmark.

``python -m eh_bag.loadgen --rate 1000 --duration 10`` publishes one message
per period on each topic of :data:`eh_msgs_py.topics.ALL_TOPICS` (with the
contract's QoS and realistic contents: the joint names, the five reference
entries, a diagnostics status) and prints one JSON line with the number
published per topic and the publishing time. Message ``k`` of a run carries
the stamp ``k * period`` so a reader can check order and completeness. It
waits for the given number of subscribers on every topic, and then
:data:`SETTLE_S`, before the first message (a volatile topic does not replay
what was sent before a subscriber matched), and for every message to be
acknowledged before it exits.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.utilities import try_shutdown
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState

from eh_msgs_py import qos as contract_qos
from eh_msgs_py import topics as contract

SETTLE_S = 1.0
"""Pause between seeing the subscribers matched and the first message [s] (see :func:`run`)."""
ACK_WAIT_S = 10.0
"""How long, in all, to wait for the subscribers to acknowledge every message [s]."""


def _joint(name: Sequence[str], position: Sequence[float], velocity: Sequence[float] = ()) -> JointState:
    msg = JointState()
    msg.name = list(name)
    msg.position = list(position)
    msg.velocity = list(velocity)
    return msg


def _messages() -> list[tuple[contract.Topic, Any]]:
    pressure = FluidPressure()
    pressure.fluid_pressure = 1.5e6
    command = JointState()
    command.name = [contract.SERVOVALVE_JOINT]
    command.effort = [0.1]
    diagnostics = DiagnosticArray()
    diagnostics.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.OK,
            name="loadgen",
            message="synthetic",
            hardware_id="none",
            values=[
                KeyValue(key="period_mean_s", value="0.001"),
                KeyValue(key="missed_deadlines", value="0"),
            ],
        )
    ]
    return [
        (contract.JOINT_STATES, _joint([contract.PISTON_JOINT], [0.01], [0.02])),
        (contract.LOAD_PRESSURE, pressure),
        (contract.SPOOL, _joint([contract.SPOOL_JOINT], [1e-4], [0.0])),
        (contract.SERVOVALVE_COMMAND, command),
        (contract.REFERENCE, _joint(contract.REFERENCE_NAMES, [0.01, 0.0, 0.0, 0.0, 0.0])),
        (contract.DIAGNOSTICS, diagnostics),
        (contract.CLOCK, Clock()),
    ]


def _qos(topic: contract.Topic, depth: int | None) -> Any:
    """The contract's QoS of ``topic``, with another history depth if given."""
    if topic is contract.DIAGNOSTICS:
        base = contract_qos.DIAGNOSTICS_QOS
    elif topic is contract.CLOCK:
        base = contract_qos.CLOCK_QOS
    else:
        base = contract_qos.CONTROL_QOS
    if depth is None:
        return base
    return QoSProfile(
        history=base.history, depth=depth, reliability=base.reliability, durability=base.durability
    )


def _stamp(msg: Any, stamp: Time) -> None:
    if isinstance(msg, Clock):
        msg.clock = stamp
    else:
        msg.header.stamp = stamp


def run(
    namespace: str,
    rate_hz: float,
    duration_s: float,
    subscribers: int,
    wait_s: float,
    clock: bool = True,
    settle_s: float = SETTLE_S,
    on_start: Callable[[], object] | None = None,
    depth: int | None = None,
) -> tuple[dict[str, int], float]:
    """Publish for ``duration_s`` at ``rate_hz`` on every topic (/clock only if ``clock``).

    ``depth`` replaces the contract's publisher history depth (how long a
    reliable publisher can wait for a stalled subscriber: depth periods).
    Returns the number published per resolved topic name, and the time from
    the first to the last message [s].
    """
    node = Node("eh_loadgen")
    items = [
        (node.create_publisher(type(msg), t.resolve(namespace), _qos(t, depth)), t, msg)
        for t, msg in _messages()
        if clock or t is not contract.CLOCK
    ]
    deadline = time.monotonic() + wait_s
    while any(p.get_subscription_count() < subscribers for p, _, _ in items):
        if time.monotonic() > deadline:
            missing = [t.resolve(namespace) for p, t, _ in items if p.get_subscription_count() < subscribers]
            raise TimeoutError(f"no {subscribers} subscriber(s) on {missing} after {wait_s} s")
        time.sleep(0.01)
    # A publisher sees a subscription matched before that subscription has matched the publisher;
    # samples sent in between are dropped by the reader. Let discovery settle on both sides.
    time.sleep(settle_s)
    if on_start is not None:
        on_start()
    period = 1.0 / rate_hz
    steps = round(duration_s * rate_hz)
    counts = dict.fromkeys((t.resolve(namespace) for _, t, _ in items), 0)
    start = time.monotonic()
    for k in range(steps):
        delay = start + k * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        ns = round(k * period * 1e9)
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        for publisher, topic, msg in items:
            _stamp(msg, stamp)
            publisher.publish(msg)
            counts[topic.resolve(namespace)] += 1
    ack_deadline = time.monotonic() + ACK_WAIT_S
    publishing_s = time.monotonic() - start
    for publisher, _, _ in items:
        publisher.wait_for_all_acked(Duration(seconds=max(0.0, ack_deadline - time.monotonic())))
    node.destroy_node()
    return counts, publishing_s


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: publish, then print the counts and timings as one JSON line."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], prog="python -m eh_bag.loadgen")
    parser.add_argument(
        "--namespace", default=contract.DEFAULT_NAMESPACE, help="contract namespace (default /eh)"
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="messages per second per topic [Hz]")
    parser.add_argument("--duration", type=float, default=5.0, help="publishing time [s]")
    parser.add_argument("--subscribers", type=int, default=1, help="subscribers to wait for on every topic")
    parser.add_argument(
        "--clock",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="publish /clock too (default: yes)",
    )
    parser.add_argument(
        "--announce", action="store_true", help="print 'publishing' when the first message goes"
    )
    parser.add_argument(
        "--depth", type=int, default=None, help="publisher history depth (default: the contract's)"
    )
    parser.add_argument("--wait", type=float, default=30.0, help="how long to wait for them [s]")
    args = parser.parse_args(argv)
    rclpy.init()
    try:
        t0 = time.monotonic()
        announce = (lambda: print("publishing", flush=True)) if args.announce else None
        counts, publishing_s = run(
            args.namespace,
            args.rate,
            args.duration,
            args.subscribers,
            args.wait,
            args.clock,
            on_start=announce,
            depth=args.depth,
        )
        print(
            json.dumps(
                {"published": counts, "publishing_s": publishing_s, "elapsed_s": time.monotonic() - t0}
            ),
            flush=True,
        )
    except TimeoutError as err:
        print(f"loadgen: {err}", file=sys.stderr)
        return 1
    finally:
        try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
