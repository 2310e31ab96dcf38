"""The Foxglove WebSocket server of eh-live (foxglove-sdk), its channels and its counters.

Every relayed topic is one channel: message encoding ``cdr``, schema ``ros2msg`` (the type's
definition with its dependencies, as rosbag2 writes it into MCAP), the message data the CDR bytes DDS
delivered or the bag holds, untouched. This is what foxglove_bridge offers for ROS 2 topics, so the
Foxglove app decodes them as it does a bag.

The SDK's server runs on threads of its own (Rust, no Python lock held): :meth:`LiveServer.log` hands
it the bytes and returns. Each client has a queue of ``backlog`` messages; a client that does not read
loses its oldest messages (the SDK drops them and logs "outbox for client ... full" once per episode),
never the relay's time, and the loop never waits for eh-live (its views are best effort, DDS drops for
a slow reader). The SDK does not say how many it dropped: eh-live counts the episodes
(``slow_client_episodes``), and a client sees what it lost from the windows' continuity (each
envelope message is one 10 ms window, :func:`eh_msgs_py.views.window_of` of its stamp; the benchmark
counts so).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import foxglove
from foxglove.websocket import (
    Capability,
    ChannelView,
    Client,
    PlaybackControlRequest,
    PlaybackState,
    ServerListener,
)

from eh_bag.storage import message_definition

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
DEFAULT_BACKLOG = 1024
"""Messages a client's queue holds before the oldest are dropped (the SDK's default)."""
SDK_LOGGER = "foxglove"


def schema_for(type_name: str, definition: str | None = None) -> foxglove.Schema:
    """The ``ros2msg`` schema of ``type_name`` (``pkg/msg/Type``); ``definition``: a bag's text."""
    text = definition if definition is not None else message_definition(type_name)[0]
    return foxglove.Schema(name=type_name, encoding="ros2msg", data=text.encode("utf-8"))


@dataclass
class Counters:
    """What eh-live did (printed with ``--stats`` and at exit)."""

    received: dict[str, int] = field(default_factory=dict)
    """Messages taken per topic (from DDS or from the bag)."""
    logged: int = 0
    """Messages handed to the server while at least one client was subscribed to their channel."""
    slow_client_episodes: int = 0
    """The SDK's "outbox full" reports: a client's queue overflowed and its oldest messages were dropped."""
    subscriptions: int = 0
    unsubscriptions: int = 0


class _OutboxFull(logging.Handler):
    """Counts the SDK's reports of a full client queue (its Rust log, forwarded to Python logging)."""

    def __init__(self, counters: Counters) -> None:
        super().__init__(logging.INFO)
        self._counters = counters

    def emit(self, record: logging.LogRecord) -> None:
        if "outbox for client" in record.getMessage():
            self._counters.slow_client_episodes += 1


class _Listener(ServerListener):
    """The server's callbacks (SDK threads): counts subscriptions, forwards playback requests."""

    def __init__(self, owner: LiveServer) -> None:
        self._owner = owner

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self._owner.lock:
            self._owner.counters.subscriptions += 1
            self._owner.subscribed.setdefault(channel.topic, set()).add(client.id)
        hook = self._owner.subscribe_hook
        if hook is not None:
            hook()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self._owner.lock:
            self._owner.counters.unsubscriptions += 1
            self._owner.subscribed.get(channel.topic, set()).discard(client.id)

    def on_playback_control_request(self, request: PlaybackControlRequest) -> PlaybackState | None:
        handler = self._owner.playback_handler
        return handler(request) if handler is not None else None


class LiveServer:
    """A Foxglove WebSocket server with one channel per topic (created on first use)."""

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        *,
        name: str = "eh-live",
        backlog: int = DEFAULT_BACKLOG,
        playback_time_range: tuple[int, int] | None = None,
        playback_handler: Callable[[PlaybackControlRequest], PlaybackState | None] | None = None,
    ) -> None:
        self.lock = threading.Lock()
        self.counters = Counters()
        self.subscribed: dict[str, set[int]] = {}
        self.playback_handler = playback_handler
        self.subscribe_hook: Callable[[], None] | None = None
        """Called (on an SDK thread) at each subscription: the player starts on the first."""
        self._channels: dict[str, foxglove.Channel] = {}
        self._handler = _OutboxFull(self.counters)
        sdk_log = logging.getLogger(SDK_LOGGER)
        sdk_log.addHandler(self._handler)
        sdk_log.setLevel(min(sdk_log.getEffectiveLevel(), logging.INFO))
        capabilities = [Capability.Time] if playback_time_range is not None else []
        self.server = foxglove.start_server(
            name=name,
            host=host,
            port=port,
            capabilities=capabilities,
            server_listener=_Listener(self),
            playback_time_range=playback_time_range,
            message_backlog_size=backlog,
        )

    @property
    def port(self) -> int:
        """The port the server listens on (the one asked for, or the one chosen for port 0)."""
        return self.server.port

    def add_channel(self, topic: str, type_name: str, definition: str | None = None) -> foxglove.Channel:
        """The channel of ``topic`` (advertised to every client from now on)."""
        channel = self._channels.get(topic)
        if channel is None:
            channel = foxglove.Channel(
                topic, schema=schema_for(type_name, definition), message_encoding="cdr"
            )
            self._channels[topic] = channel
            self.counters.received.setdefault(topic, 0)
        return channel

    def log(self, topic: str, data: bytes, log_time_ns: int | None = None) -> None:
        """Send ``data`` (CDR bytes) on ``topic``'s channel to its subscribed clients; never blocks."""
        self.counters.received[topic] += 1
        channel = self._channels[topic]
        if self.subscribed.get(topic):
            self.counters.logged += 1
        channel.log(data, log_time=log_time_ns if log_time_ns is not None else time.time_ns())

    def subscribers(self) -> int:
        """Clients subscribed to at least one channel."""
        with self.lock:
            return len(set().union(*self.subscribed.values())) if self.subscribed else 0

    def stats(self) -> dict[str, Any]:
        """The counters as a flat mapping (for the status line and the exit summary)."""
        c = self.counters
        return {
            "received": dict(c.received),
            "received_total": sum(c.received.values()),
            "logged_to_subscribers": c.logged,
            "slow_client_episodes": c.slow_client_episodes,
            "subscriptions": c.subscriptions,
            "unsubscriptions": c.unsubscriptions,
            "subscribed_clients": self.subscribers(),
        }

    def stop(self) -> None:
        """Close the channels and stop the server."""
        for channel in self._channels.values():
            channel.close()
        self.server.stop()
        logging.getLogger(SDK_LOGGER).removeHandler(self._handler)
