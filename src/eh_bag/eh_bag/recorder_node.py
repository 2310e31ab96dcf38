"""Recorder node: the contract topics, /diagnostics (+ /clock), the e-stop and the views into an MCAP bag.

Run it as its own process (``recorder_node`` / ``ros2 run eh_bag
recorder_node``), or in the container's process for a lockstep run
(:mod:`eh_bringup.container`: :meth:`Recorder.run` in a thread of its own),
never beside a real-time loop in one process. Subscriptions
are raw (``raw=True``): the CDR bytes DDS delivers go to the bag untouched,
nothing is decoded or re-encoded. The node is not spun by an executor:
rclpy's SingleThreadedExecutor costs about 100 us of Python per message
(85 % of a core at 7000 msg/s here) and the EventsExecutor fails on raw
subscriptions (rclpy 7.1.6); instead :meth:`Recorder.run` takes every
waiting message of each subscription in a batch (``take_message``, as the
executor does) and sleeps 1 ms when none waits (in the container, which
hosts the loop's nodes: 10 ms, :data:`HOSTED_IDLE_SLEEP_S`). The receive time
logged is DDS's ``received_timestamp`` (ns since the epoch), so the batching
costs no time accuracy. Each take's messages go on a queue as one batch; one
writer thread drains it into :class:`eh_bag.storage.BagWriter`, so a slow
disk never blocks reception.

Hosted in the container, the recorder takes the messages of the loop's own
publishers at publication instead (:meth:`Recorder.record_from`): the
publisher serializes the message once and queues those CDR bytes for the
bag, and its topic's DDS subscription here is destroyed. The bytes go to DDS
as well whenever the topic has a subscriber (another process, a tool); with
none a publication would reach nobody, and is not made. The bag holds the
same bytes; the log and publish times are the publication's (system clock,
as DDS's reception time). A 1 kHz topic then costs no delivery inside the
participant and no take (docs/performance.md, "The recorder takes at
publication"). Should a tapped publisher be destroyed while the run goes on
(the controller cleaned up through its lifecycle services), the recorder
subscribes to its topic again within :data:`TAP_CHECK_PERIOD_S`.
The publishers' offered QoS of each topic is read from the ROS
graph (``get_publishers_info_by_topic``) when its first message arrives
(polled a little longer if the graph does not know the publisher yet; the
writer holds the topic's first messages meanwhile) and is then fixed for
the bag: it is part of every part's channel and of metadata.yaml.

Parameters (all read once at start):

The contract topics are recorded under the node's namespace (``--ros-args
-r __ns:=/eh``, launch ``namespace``; eh-bringup pushes ``/eh``).
The controller's decimated views (``view/*``, :mod:`eh_msgs_py.views`) are
recorded beside them (best effort, as the controller publishes them).
- ``output`` (str, default ``bags/<YYYYmmdd-HHMMSS>``): bag folder; must not
  exist (the recorder never overwrites a bag and exits with an error).
- ``record_clock`` (bool, default false): also record /clock (lockstep mode).
- ``use_sim_time`` (bool, default false; ROS's standard parameter): true, like
  ``record_clock`` true, means a lockstep run (sensor subscriptions reliable).
- ``split_duration_s`` (float [s], default 0 = never): start a new part after this long.
- ``split_size_bytes`` (int [B], default 0 = never): start a new part at this size.
- ``compression`` (str, default ``zstd``): chunk compression, none, zstd or lz4.
- ``fifo_priority`` (int, default 0 = off): SCHED_FIFO priority for every thread of
  the recorder when permitted, so that a loaded machine does not starve it.
- ``flush_period_s`` (float [s], default 0.5, at most 0.6): with the 0.4 s the writer may hold
  a topic's first messages for their QoS, the most a SIGKILL loses.

QoS (:func:`contract_qos_for`): the sensor topics (joint_states, load_pressure,
spool) follow the controller's rule, best effort in real time (a driver
publishing them with SensorDataQoS is recorded, a reliable one too), reliable
in lockstep (``use_sim_time`` or ``record_clock`` true: every step in the bag);
the other topics as the contract offers them, reliable (``estop`` transient local too, so the
bag starts with the panel's state when it was published before the recorder).

SIGINT or SIGTERM finish the bag cleanly (summaries, metadata.yaml); after
SIGKILL run ``eh-bag recover BAG``.
"""

from __future__ import annotations

import importlib
import os
import queue
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import (  # type: ignore[import-untyped]
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.clock import Clock as RosClock
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.serialization import serialize_message
from rclpy.utilities import ok as rclpy_ok
from rclpy.utilities import try_shutdown
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState

from eh_bag.fleet import fleet_data
from eh_bag.storage import COMPRESSIONS, BagError, BagWriter, TopicInfo, WriterOptions, message_definition
from eh_msgs_py import qos as contract_qos
from eh_msgs_py import topics as contract
from eh_msgs_py import views
from eh_msgs_py.cdr import encode_clock, encode_fluid_pressure, encode_joint_state
from eh_msgs_py.hosted import release_clock
from eh_msgs_py.params import ParameterError
from eh_msgs_py.ros2_control import load_map
from eh_msgs_py.runtime.environment import dds_profile_env
from eh_msgs_py.runtime.scheduling import fifo_all_threads
from eh_msgs_py.runtime.signals import stop_with_parent
from eh_msgs_py.runtime.startup import check_parameter_overrides, init_ros
from eh_msgs_py.validation import ParamSpecs, check_declared, descriptor, time_mode_of

RECORDER_DEPTH = 5000
"""Subscription history depth: the DDS reader cache holds 5 s at 1 kHz while the recorder is starved."""

DRAIN_BATCH = 200
"""Most messages taken from one subscription before the next one gets its turn."""
IDLE_SLEEP_S = 0.001
"""Pause when no subscription had a message [s]: the receive time is DDS's, so it costs no accuracy."""
HOSTED_IDLE_SLEEP_S = 0.01
"""The same in the container's process (:mod:`eh_bringup.container`), where the recorder's thread shares the
interpreter lock with the control cycle: one take of about ten periods' messages instead of one a period,
and one wake-up of the writer thread per take instead of one per message (measured in real time, three
alternating 20 s runs: the two recorder threads 6-7 % and 3-4 % of a core against 9-11 % and 10-11 %, the
same tracking; docs/performance.md, "Less for the recorder"). Inside one participant the reader's history
(:data:`RECORDER_DEPTH`) holds them."""
QOS_POLL_PERIOD_S = 0.02
"""How often the graph is asked for the offered QoS of topics whose publishers it did not know yet [s]."""
SUBSCRIBER_CHECK_NS = 50_000_000
"""A tapped publisher asks DDS for its subscriber count at most this often [ns] (the call cost as much as
the rest of a publication): a subscriber that matches gets the topic within 50 ms more, which a
volatile subscription's matching leaves open anyway."""
TAP_CHECK_PERIOD_S = 1.0
"""How often the recorder checks that the publishers it takes from at publication still exist [s]."""

_STOP = object()
_ENCODERS: dict[Any, Any] = {
    JointState: encode_joint_state,
    FluidPressure: encode_fluid_pressure,
    Clock: encode_clock,
}


RIG_INPUT = "ros2_control rig"
"""``Topic.publisher`` of a ros2_control rig's state topics (recorded with the sensor topics' QoS)."""


def rig_topics(path: str) -> list[contract.Topic]:
    """The topics of the ros2_control rig that the map ``path`` names (:mod:`eh_msgs_py.ros2_control`):
    what the loop took from the rig and what it sent to it."""
    mapping = load_map(path)
    found = []
    for name, type_name in mapping.rig_topics():
        out = name == mapping.command_topic
        publisher = "controller (ros2_control adapter)" if out else RIG_INPUT
        found.append(contract.Topic(name, type_name, contract.CONTROL_RATE_HZ, publisher, "ros2_control rig"))
    return found


def default_output(now: datetime | None = None) -> str:
    """``bags/<YYYYmmdd-HHMMSS>`` (relative to the working directory), one folder per run."""
    return str(Path("bags") / (now or datetime.now()).strftime("%Y%m%d-%H%M%S"))


def contract_qos_for(topic: contract.Topic, mode: str) -> QoSProfile:
    """The contract's QoS for ``topic`` in ``mode`` (lockstep or realtime) with a deep history.

    The sensor topics follow the controller's rule (:func:`eh_msgs_py.qos.sensor_subscription_qos`):
    best effort in real time, so a driver publishing them with SensorDataQoS is recorded too (a
    best-effort reader matches reliable and best-effort writers), reliable in lockstep, where the bag
    must not lose a step. Every other topic is subscribed as the contract offers it.
    """
    if topic in contract.SENSOR_TOPICS or topic.publisher == RIG_INPUT:
        base = contract_qos.sensor_subscription_qos(mode)
    elif topic in views.VIEW_TOPICS:
        base = contract_qos.VIEW_QOS  # best effort: the controller publishes them so
    else:
        base = {
            contract.DIAGNOSTICS.name: contract_qos.DIAGNOSTICS_QOS,
            contract.CLOCK.name: contract_qos.CLOCK_QOS,
            contract.ESTOP.name: contract_qos.ESTOP_QOS,
        }.get(topic.name, contract_qos.CONTROL_QOS)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RECORDER_DEPTH,
        reliability=base.reliability,
        durability=base.durability,
    )


def _duration(ns: int) -> QosTime:
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile as the rosbags ``Qos`` stored in the bag (same rmw enum values)."""
    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        _duration(profile.deadline.nanoseconds),
        _duration(profile.lifespan.nanoseconds),
        QosLiveliness(int(profile.liveliness)),
        _duration(profile.liveliness_lease_duration.nanoseconds),
        bool(profile.avoid_ros_namespace_conventions),
    )


def message_class(type_name: str) -> Any:
    """The rosidl Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class Recorder(Node):
    """Subscribes raw to the contract topics and feeds the writer thread."""

    def __init__(self) -> None:
        super().__init__("recorder_node")
        specs = parameter_specs()
        for name, (default, desc) in specs.items():
            self.declare_parameter(name, default, desc)
        # Before the bag folder exists: unknown names, then the values' choices (rclpy checked ranges).
        check_parameter_overrides(self)
        check_declared(specs, {name: self.get_parameter(name).value for name in specs})
        # The contract topics under the node's own namespace (``__ns``, launch ``namespace``).
        namespace = self.get_namespace()
        output = str(self.get_parameter("output").value) or default_output()
        options = WriterOptions(
            split_duration_s=float(self.get_parameter("split_duration_s").value),
            split_size_bytes=int(self.get_parameter("split_size_bytes").value),
            compression=str(self.get_parameter("compression").value),
            flush_period_s=float(self.get_parameter("flush_period_s").value),
            custom_data={
                **fleet_data(
                    str(self.get_parameter("rig_id").value),
                    namespace,
                    str(self.get_parameter("plant_file").value),
                    str(self.get_parameter("design_file").value),
                ),
                "recorder": "eh_bag.recorder_node",
            },
        )
        wanted = [
            t
            for t in (*contract.RECORDED_TOPICS, *views.VIEW_TOPICS)
            if t is not contract.CLOCK or self.get_parameter("record_clock").value
        ]
        if rig_file := str(self.get_parameter("ros2_control_file").value):
            wanted += rig_topics(rig_file)
        # Lockstep when the recorder follows sim time (the nodes' rule, time_mode_of) or records /clock
        # (only lockstep has a /clock): eh-bringup, lockstep.yaml and the launch file's params set both.
        self.mode = time_mode_of(self, "lockstep" if self.get_parameter("record_clock").value else "")
        self.writer = BagWriter(output, options)
        self.topic_names = [t.resolve(namespace) for t in wanted]
        for topic, name in zip(wanted, self.topic_names, strict=True):
            info = TopicInfo(name, topic.type_name, (), message_definition(topic.type_name)[1])
            self.writer.add_topic(info, await_qos=True)
        self.received = [0] * len(wanted)
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._qos_known = [False] * len(wanted)
        self.failure: BaseException | None = None
        self._thread = threading.Thread(target=self._write_loop, name="bag-writer", daemon=True)
        self._thread.start()
        # record_from: (index, log time, CDR bytes, publish time) appended at publication; the tapped
        # publishers with their nodes, by topic index.
        self._published: deque[tuple[int, int, bytes, int]] = deque()
        self._tapped: dict[int, tuple[Node, Any]] = {}
        # Held while taking from the DDS subscriptions or changing them (record_from runs in another thread).
        self._lock = threading.Lock()
        self._topics = wanted
        # Not ``_subscriptions``: that is rclpy's own list of the node's subscriptions. Named so until
        # 2026-12-18, this list replaced it, and the TimeSource's /clock subscription, left out, could not
        # be destroyed (Node.destroy_subscription returns False for a subscription not in its list).
        # None: the topic is taken at publication (record_from).
        self._raw_subscriptions: list[Any] = [self._subscribe(index) for index in range(len(wanted))]
        note = fifo_all_threads(int(self.get_parameter("fifo_priority").value))
        self.get_logger().info(
            f"recording {len(wanted)} topics into {self.writer.folder} ({self.mode}: sensors "
            f"{'reliable' if self.mode == 'lockstep' else 'best effort'}){note}"
        )

    def _subscribe(self, index: int) -> Any:
        topic = self._topics[index]
        return self.create_subscription(
            message_class(topic.type_name),
            self.topic_names[index],
            _never_called,
            contract_qos_for(topic, self.mode),
            raw=True,
        )

    def record_from(self, node: Node, publisher: Any) -> bool:
        """Take what ``publisher`` (of ``node``, in this process) publishes at publication, instead of from
        DDS; False when its topic is not recorded or is taken from another publisher already.

        The publisher's ``publish`` is replaced: the message is serialized once and queued for the bag,
        and the bytes are published when the topic has a subscriber (a publication with none reaches
        nobody). A lifecycle publisher that is not active publishes (rclpy warns) and records nothing,
        as before. What the topic's DDS subscription still holds is taken first; then it is destroyed.
        Call it once the publishers' start gates opened (they count the recorder's subscriptions),
        between two publications of the topic.
        """
        with self._lock:
            return self._record_from(node, publisher)

    def _record_from(self, node: Node, publisher: Any) -> bool:
        try:
            index = self.topic_names.index(publisher.topic_name)
        except ValueError:
            return False
        # /diagnostics has a publisher in every node (and in other processes): always from DDS.
        if index in self._tapped or self._topics[index] is contract.DIAGNOSTICS:
            return False
        publish = publisher.publish
        subscribers = publisher.get_subscription_count
        published = self._published
        # The loop's types by eh_msgs_py.cdr (a third of the cost); rmw's serializer leaves up to 8 stray
        # bytes after a JointState's last field, which rosbags refuses ("CDR message size mismatch").
        encode = _ENCODERS.get(publisher.msg_type, serialize_message)
        next_count_ns = 0
        count = 0

        def publish_and_record(msg: Any) -> None:
            if not getattr(publisher, "is_activated", True):
                publish(msg)
                return
            nonlocal next_count_ns, count
            data = msg if isinstance(msg, bytes) else encode(msg)
            now = time.time_ns()
            if now >= next_count_ns:
                count = subscribers()
                next_count_ns = now + SUBSCRIBER_CHECK_NS
            if count:
                publish(data)
            published.append((index, now, data, now))

        self._take(index, self._queue.put)
        subscription, self._raw_subscriptions[index] = self._raw_subscriptions[index], None
        self.destroy_subscription(subscription)
        publisher.publish = publish_and_record
        self._tapped[index] = (node, publisher)
        return True

    def _check_tapped(self) -> None:
        """Subscribe again to the topic of a tapped publisher that its node destroyed."""
        with self._lock:
            for index, (node, publisher) in list(self._tapped.items()):
                if all(p is not publisher for p in node.publishers):
                    del self._tapped[index]
                    self._raw_subscriptions[index] = self._subscribe(index)
                    name = self.topic_names[index]
                    self.get_logger().info(f"{name}: its publisher went; recorded from DDS")

    def drain(self) -> int:
        """Take every message waiting (published here, or in the DDS subscriptions as raw CDR) and queue
        them, as one batch; returns how many."""
        batch: list[tuple[int, int, bytes, int]] = []
        published = self._published
        while published:
            message = published.popleft()
            self._count(message[0], 1)
            batch.append(message)
        with self._lock:
            for index, subscription in enumerate(self._raw_subscriptions):
                if subscription is not None:
                    self._take(index, batch.extend)
        if batch:
            self._queue.put(batch)
        return len(batch)

    def _take(self, index: int, sink: Any) -> None:
        """Take up to DRAIN_BATCH messages of subscription ``index`` and hand them to ``sink`` as a list."""
        subscription = self._raw_subscriptions[index]
        handle = subscription.handle
        msg_type = subscription.msg_type
        taken: list[tuple[int, int, bytes, int]] = []
        with handle:
            while len(taken) < DRAIN_BATCH:
                message = handle.take_message(msg_type, True)
                if message is None:
                    break
                data, info = message
                received = info["received_timestamp"] or time.time_ns()
                taken.append((index, received, data, info["source_timestamp"]))
        if taken:
            self._count(index, len(taken))
            sink(taken)

    def _count(self, index: int, taken: int) -> None:
        if self.received[index] == 0:
            self._update_qos(index)
        self.received[index] += taken

    def run(self, stop: threading.Event | None = None, idle_sleep_s: float = IDLE_SLEEP_S) -> None:
        """Take messages until rclpy shuts down (SIGINT/SIGTERM) or ``stop`` is set (a host process, the
        container, stops it after the loop's nodes); poll the graph for QoS meanwhile. ``idle_sleep_s``:
        the pause when nothing waited [s]."""
        next_qos_poll = next_tap_check = time.monotonic()
        while rclpy_ok(context=self.context) and self.failure is None and not (stop and stop.is_set()):
            if not self.drain():
                time.sleep(idle_sleep_s)
            now = time.monotonic()
            if self._tapped and now >= next_tap_check:
                self._check_tapped()
                next_tap_check = now + TAP_CHECK_PERIOD_S
            if now >= next_qos_poll and not all(self._qos_known):
                self._poll_qos()
                next_qos_poll = now + QOS_POLL_PERIOD_S

    def _offered_qos(self, index: int) -> tuple[Qos, ...]:
        return tuple(
            to_bag_qos(p.qos_profile) for p in self.get_publishers_info_by_topic(self.topic_names[index])
        )

    def _update_qos(self, index: int) -> None:
        """Hand the topic's offered QoS to the writer once the graph knows its publishers."""
        if self._qos_known[index]:
            return
        offered = self._offered_qos(index)
        if offered:
            self._qos_known[index] = True
            self._queue.put(("qos", index, offered))

    def _poll_qos(self) -> None:
        # The graph can learn of a publisher a little after its first message arrives.
        for index, count in enumerate(self.received):
            if count:
                self._update_qos(index)

    def _write_loop(self) -> None:
        writer = self.writer
        get = self._queue.get
        timeout = writer.options.flush_period_s / 2
        try:
            while True:
                try:
                    item = get(timeout=timeout)
                except queue.Empty:
                    writer.tick()
                    continue
                if item is _STOP:
                    break
                if isinstance(item, list):
                    for message in item:
                        writer.write(*message)
                else:
                    writer.set_offered_qos(item[1], item[2])
                writer.tick()
        except Exception as err:  # a disk error must end the run loudly, not lose data silently
            self.failure = err
            self.context.try_shutdown()
        finally:
            try:
                writer.close()
            except Exception as err:
                self.failure = self.failure or err

    def finish(self) -> None:
        """Stop the writer thread after it wrote everything queued; close the bag."""
        self._queue.put(_STOP)
        self._thread.join()

    def summary(self) -> str:
        """One line per topic: messages received and written."""
        return "\n".join(
            f"  {name}: {self.received[i]} received, {self.writer.topic_counts[i]} written"
            for i, name in enumerate(self.topic_names)
        )

    def take_clock(self) -> RosClock | None:
        """Hosted in the container's lockstep cycle: the clock the cycle sets to each sample's stamp, the
        /clock subscription of the node's TimeSource destroyed (eh_msgs_py.hosted.release_clock)."""
        return release_clock(self._time_source, self.get_clock())


def _never_called(data: bytes) -> None:
    """Subscriptions need a callback; the recorder takes their messages itself (:meth:`Recorder.drain`)."""
    raise AssertionError("the recorder is not spun by an executor")


def parameter_specs() -> ParamSpecs:
    """Every parameter the recorder declares: name -> (default, descriptor); eh-bringup checks a run's
    values against them before start."""
    return {
        "output": (
            "",
            _desc("bag folder to create (default bags/<YYYYmmdd-HHMMSS>); never overwritten"),
        ),
        "record_clock": (False, _desc("also record /clock (lockstep simulation)")),
        "split_duration_s": (
            0.0,
            _desc("start a new bag part after this many seconds [s]; 0 = never", float_range=(0.0, 1e9)),
        ),
        "split_size_bytes": (
            0,
            _desc("start a new bag part at this size [B]; 0 = never", int_range=(0, 2**62)),
        ),
        "compression": (
            "zstd",
            descriptor("chunk compression", choices=tuple(sorted(COMPRESSIONS)), read_only=True),
        ),
        "flush_period_s": (
            0.5,
            _desc("close a chunk at least this often [s]: the most a SIGKILL loses", float_range=(0.01, 0.6)),
        ),
        "fifo_priority": (
            0,
            _desc(
                "SCHED_FIFO priority of all the recorder's threads when permitted; 0 = off", int_range=(0, 99)
            ),
        ),
        "rig_id": ("", _desc("rig the bag is filed under (default: the host name)")),
        "plant_file": ("", _desc("plant file in use, hashed into the bag (empty: default)")),
        "design_file": ("", _desc("design plant file in use (empty: the preset's model)")),
        "ros2_control_file": (
            "",
            _desc("a ros2_control rig's map (eh_msgs_py.ros2_control): its topics are recorded too"),
        ),
    }


def _desc(
    text: str, *, float_range: tuple[float, float] | None = None, int_range: tuple[int, int] | None = None
) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=text, read_only=True)
    if float_range is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=float_range[0], to_value=float_range[1])
        ]
    if int_range is not None:
        descriptor.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1], step=1)]
    return descriptor


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``recorder_node``; ROS arguments (``--ros-args -p output:=...``) as usual."""
    dds_profile_env(os.environ)  # the project's Fast DDS profile, as every node (a user's own wins)
    init_ros("recorder_node", argv if argv is not None else sys.argv)
    # rclpy's handlers finish the bag on SIGINT/SIGTERM; a dead supervisor sends SIGTERM.
    stop_with_parent()
    recorder: Recorder | None = None
    code = 0
    try:
        recorder = Recorder()
        recorder.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ParameterException) as err:
        # ParameterException: rclpy refused a value at declaration (out of range, wrong type).
        print(f"recorder_node: {' '.join(str(err).split())}", file=sys.stderr)
        code = 2
    except (BagError, ValueError) as err:
        print(f"recorder_node: {err}", file=sys.stderr)
        code = 1
    finally:
        if recorder is not None:
            recorder.finish()
            if recorder.failure is not None:
                print(
                    f"recorder_node: writing {recorder.writer.folder} failed: {recorder.failure}",
                    file=sys.stderr,
                )
                code = 1
            print(
                f"recorder_node: bag {recorder.writer.folder} closed\n{recorder.summary()}", file=sys.stderr
            )
            recorder.destroy_node()
        if rclpy_ok():
            try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
