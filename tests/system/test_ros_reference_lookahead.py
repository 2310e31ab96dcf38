"""The lockstep reference node sends ref(t_k + 1 period) ahead, each stamp once (real process, real DDS).

The probe stands in for the simulator: one joint_states sample (the
engagement position) and /clock ticks; it records what the reference node
publishes. The look-ahead is what takes the reference off the lockstep
loop's critical path (see ``python -m eh_bringup.bench.lockstep``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from helpers import RosProbe, wait_until
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from eh_bringup.bringup import REFERENCE
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import conversions as conv
from eh_msgs_py import topics
from eh_msgs_py.qos import CLOCK_QOS, CONTROL_QOS

pytestmark = [pytest.mark.ros]

T0_NS = 2_000_000_000
PERIOD_NS = 1_000_000


def _stamps_ns(received: Any) -> list[int]:
    messages, _ = received.snapshot()
    return [int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec) for m in messages]


@pytest.mark.parametrize("lookahead", [0, 1, 3])
def test_lockstep_reference_sends_the_next_steps_ahead_once(
    lookahead: int, ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    params = write_params_file(
        tmp_path / "params.yaml",
        {
            REFERENCE.name: {
                "mode": "lockstep",
                "lookahead_steps": lookahead,
                "settle_s": 0.0,
                "blend_time_s": 0.5,
            }
        },
    )
    received = ros_probe.subscribe(JointState, topics.REFERENCE.resolve(), CONTROL_QOS)
    piston = ros_probe.publisher(JointState, topics.JOINT_STATES.resolve(), CONTROL_QOS)
    clock = ros_probe.publisher(Clock, topics.CLOCK.name, CLOCK_QOS)
    ros_processes.start(REFERENCE.name, ros_argv(REFERENCE.executable, [params]))
    assert wait_until(
        lambda: piston.get_subscription_count() > 0 and clock.get_subscription_count() > 0, 30.0
    ), "reference node did not subscribe"

    def tick(t_ns: int) -> None:
        clock.publish(conv.clock_msg(t_ns * 1e-9))

    piston.publish(conv.piston_msg(conv.PistonSample(T0_NS * 1e-9, 0.004, 0.0)))
    tick(T0_NS)
    expected = [T0_NS + j * PERIOD_NS for j in range(lookahead + 1)]
    assert wait_until(lambda: len(_stamps_ns(received)) >= len(expected), 20.0), "no reference published"
    time.sleep(0.2)
    assert _stamps_ns(received) == expected

    # The next steps: only the sample that was not sent yet, so every stamp is published once.
    for k in range(1, 4):
        tick(T0_NS + k * PERIOD_NS)
    expected = [T0_NS + m * PERIOD_NS for m in range(3 + lookahead + 1)]
    assert wait_until(lambda: len(_stamps_ns(received)) >= len(expected), 10.0)
    time.sleep(0.2)
    assert _stamps_ns(received) == expected

    # A repeated /clock (the simulator re-sending a stuck step) gets all of its samples again,
    # with the same values: the generator is a function of t.
    messages_before, _ = received.snapshot()
    tick(T0_NS + 3 * PERIOD_NS)
    again = [T0_NS + (3 + j) * PERIOD_NS for j in range(lookahead + 1)]
    assert wait_until(lambda: len(_stamps_ns(received)) >= len(expected) + len(again), 10.0)
    messages, _ = received.snapshot()
    assert _stamps_ns(received)[len(expected) :] == again
    first = {_stamps_ns(received)[i]: list(m.position) for i, m in enumerate(messages_before)}
    for msg in messages[len(messages_before) :]:
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        assert list(msg.position) == first[stamp]
