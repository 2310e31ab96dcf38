"""A Foxglove WebSocket client for the tests: what the Foxglove app does with eh-live's server.

The protocol (foxglove/ws-protocol, as foxglove-sdk's server speaks it): the subprotocol is offered
at the handshake (the SDK's server accepts ``foxglove.sdk.v1``), the server sends ``serverInfo`` and
``advertise`` (JSON text frames: channels with topic, encoding, schemaName, schema), the client
sends ``subscribe`` with its own subscription ids, and each message comes as a binary frame: opcode
1, the subscription id (uint32 LE), the log time (uint64 LE, ns) and the payload (here CDR). The
payload is decoded with the advertised ``ros2msg`` schema (mcap_ros2's decoder, as a bag's).
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time
from dataclasses import dataclass, field
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 1
OP_TIME = 2
OP_PLAYBACK_STATE = 5
_HEAD = struct.Struct("<BIQ")


@dataclass
class Received:
    """One message data frame: topic, log time [ns], decoded message, raw payload."""

    topic: str
    log_time: int
    message: Any
    payload: bytes


@dataclass
class FoxgloveClient:
    """A connected client: the server's info, its channels by id, what was received."""

    ws: ClientConnection
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    subscriptions: dict[int, int] = field(default_factory=dict)
    """Subscription id -> channel id."""
    received: list[Received] = field(default_factory=list)
    statuses: list[dict[str, Any]] = field(default_factory=list)
    binary_ops: dict[int, int] = field(default_factory=dict)
    closed: bool = False
    _decoders: dict[int, Any] = field(default_factory=dict)

    @classmethod
    def open(cls, url: str, timeout: float = 10.0, receive_buffer: int = 0) -> FoxgloveClient:
        """Connect; ``receive_buffer`` > 0: the socket's SO_RCVBUF [B] (a slow client's window)."""
        sock = None
        if receive_buffer:
            host, port = url.removeprefix("ws://").rstrip("/").rsplit(":", 1)
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
            sock.connect((host, int(port)))
        ws = connect(
            url,
            sock=sock,
            subprotocols=[Subprotocol(SUBPROTOCOL)],
            open_timeout=timeout,
            max_size=None,
            legacy=True,
        )
        assert ws.subprotocol == SUBPROTOCOL, ws.subprotocol
        client = cls(ws)
        client.server_info = json.loads(str(ws.recv(timeout=timeout)))
        assert client.server_info["op"] == "serverInfo", client.server_info
        return client

    def wait_channels(self, topics: set[str], timeout: float = 10.0) -> None:
        """Read until every topic of ``topics`` is advertised."""
        deadline = time.monotonic() + timeout
        while not topics <= {c["topic"] for c in self.channels.values()}:
            remaining = deadline - time.monotonic()
            assert remaining > 0, (
                f"not advertised: {sorted(topics - {c['topic'] for c in self.channels.values()})}"
            )
            self._handle(self.ws.recv(timeout=remaining))

    def channel_id(self, topic: str) -> int:
        return next(cid for cid, c in self.channels.items() if c["topic"] == topic)

    def subscribe_unknown(self, channel_id: int) -> None:
        """Subscribe to a channel id the server never advertised."""
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 999, "channelId": channel_id}]}))

    def subscribe(self, channel_ids: list[int]) -> None:
        subs = []
        for cid in channel_ids:
            sub_id = len(self.subscriptions) + 1
            self.subscriptions[sub_id] = cid
            subs.append({"id": sub_id, "channelId": cid})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def read_for(self, seconds: float, until: Any = None) -> None:
        """Handle frames for ``seconds`` (or until ``until(self)`` is true)."""
        deadline = time.monotonic() + seconds
        while (remaining := deadline - time.monotonic()) > 0:
            if until is not None and until(self):
                return
            try:
                frame = self.ws.recv(timeout=min(remaining, 0.5))
            except TimeoutError:
                continue
            except ConnectionClosed:
                self.closed = True
                return
            self._handle(frame)

    def _handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                for channel in msg["channels"]:
                    self.channels[channel["id"]] = channel
            elif msg["op"] == "unadvertise":
                for cid in msg["channelIds"]:
                    self.channels.pop(cid, None)
            elif msg["op"] == "status":
                self.statuses.append(msg)
            return
        op = frame[0]
        self.binary_ops[op] = self.binary_ops.get(op, 0) + 1
        if op != OP_MESSAGE_DATA:
            return
        _, sub_id, log_time = _HEAD.unpack_from(frame)
        cid = self.subscriptions[sub_id]
        channel = self.channels[cid]
        decoder = self._decoders.get(cid)
        if decoder is None:
            assert channel["encoding"] == "cdr", channel
            assert channel["schemaEncoding"] == "ros2msg", channel
            schema = Schema(
                id=cid, name=channel["schemaName"], encoding="ros2msg", data=channel["schema"].encode()
            )
            decoder = DecoderFactory().decoder_for("cdr", schema)
            assert decoder is not None, channel
            self._decoders[cid] = decoder
        payload = bytes(frame[_HEAD.size :])
        self.received.append(Received(channel["topic"], log_time, decoder(payload), payload))

    def of(self, topic: str) -> list[Received]:
        return [r for r in self.received if r.topic == topic]

    def close(self) -> None:
        self.ws.close()


def disconnect_mid_message(url: str, timeout: float = 10.0) -> bytes:
    """Open a WebSocket by hand (HTTP upgrade with the subprotocol), send the first bytes of a text frame
    announcing 200 bytes of payload and only 10 of them, and close the TCP connection; the handshake
    answer."""
    host, port = url.removeprefix("ws://").rstrip("/").rsplit(":", 1)
    key = base64.b64encode(os.urandom(16)).decode()
    with socket.create_connection((host, int(port)), timeout=timeout) as sock:
        sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n"
            ).encode()
        )
        answer = sock.recv(4096)
        # FIN + text opcode, masked, 16-bit length 200, mask key, then 10 payload bytes of 200.
        sock.sendall(bytes([0x81, 0x80 | 126]) + (200).to_bytes(2, "big") + os.urandom(4) + b'{"op":"sub')
    return answer
