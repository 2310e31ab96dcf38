"""eh-live from DDS: an rclpy node subscribing raw to the views of a loop and handing them to the server.

The node subscribes, under the loop's namespace, to the five views of :mod:`eh_msgs_py.views` and to
/diagnostics (and, with ``extra`` topics, to those), all best effort with a shallow history: a best
effort reader matches the views' best effort writers and the nodes' reliable /diagnostics writers, and
never makes a writer wait or repeat (a slow eh-live loses messages at its own reader, the loop none).
Subscriptions are raw (``raw=True``): the CDR bytes go to the Foxglove channel untouched.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from eh_live.server import LiveServer
from eh_msgs_py import topics, views

RELAY_DEPTH = 20
"""History of each subscription: 200 ms of a 100 Hz view while the relay's thread is held up."""
RELAY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=RELAY_DEPTH,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def relayed_topics(extra: Sequence[topics.Topic] = ()) -> list[topics.Topic]:
    """What eh-live relays from DDS: the views, /diagnostics, then ``extra``."""
    return [*views.VIEW_TOPICS, topics.DIAGNOSTICS, *extra]


def message_class(type_name: str) -> Any:
    """The rosidl Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RelayNode(Node):
    """Subscribes to :func:`relayed_topics` under its namespace and logs each message to ``server``."""

    def __init__(self, server: LiveServer, extra: Sequence[topics.Topic] = ()) -> None:
        super().__init__("eh_live")
        self._server = server
        namespace = self.get_namespace()
        self.topic_names: list[str] = []
        self._subscriptions_raw: list[Any] = []
        for topic in relayed_topics(extra):
            name = topic.resolve(namespace)
            server.add_channel(name, topic.type_name)
            self.topic_names.append(name)
            self._subscriptions_raw.append(
                self.create_subscription(
                    message_class(topic.type_name), name, self._callback(name), RELAY_QOS, raw=True
                )
            )

    def _callback(self, name: str) -> Any:
        log = self._server.log

        def relay(raw: bytes) -> None:
            log(name, raw, time.time_ns())

        return relay
