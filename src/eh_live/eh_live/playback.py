"""eh-live --bag: a recorded run played over the Foxglove WebSocket protocol, with playback controls.

The bag's messages (every ``*.mcap`` part of a rosbag2 folder, or one ``.mcap`` file) are read once;
what is played: the views and /diagnostics (``--all``: every topic of the bag), with the bag's own
schemas, by log time. A bag recorded before the views existed (``bags/reference``) gets them derived
from its 1 kHz topics by the controller's own decimator (:class:`eh_msgs_py.views.ViewDecimator`: for
each joint_states stamp that the reference, load_pressure, spool and servovalve_command share).

The server announces the bag's time range, so the Foxglove app shows its playback bar: play, pause,
speed and seek come back as playback control requests (:meth:`Player.on_request`) and are answered
with the player's state. Without such a request (a client that only subscribes) playback starts at
the first subscription, at ``speed``.
"""

from __future__ import annotations

import bisect
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from foxglove.websocket import PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus
from mcap.reader import make_reader

from eh_bag.storage import message_definition
from eh_live.server import LiveServer
from eh_msgs_py import cdr, topics, views

START_DELAY_S = 0.5
"""Playback started by a subscription begins this much later [s]."""


class PlaybackError(ValueError):
    """The bag cannot be played (missing, no MCAP part, nothing to play)."""


@dataclass(frozen=True, slots=True)
class Recorded:
    """One message to play: its log time [ns], topic and CDR bytes."""

    log_time: int
    topic: str
    data: bytes


@dataclass
class Bag:
    """What a bag plays: messages by log time, and each topic's (type, ros2msg definition)."""

    messages: list[Recorded]
    types: dict[str, tuple[str, str]]
    derived: bool
    """The views were derived from the 1 kHz topics (the bag had none)."""

    @property
    def time_range(self) -> tuple[int, int]:
        return self.messages[0].log_time, self.messages[-1].log_time


def mcap_parts(path: Path) -> list[Path]:
    """The MCAP files of a bag folder (in name order) or the file itself."""
    if path.is_file():
        return [path]
    parts = sorted(path.glob("*.mcap"))
    if not parts:
        raise PlaybackError(f"{path}: no such bag (a rosbag2 folder with .mcap parts, or an .mcap file)")
    return parts


def _namespace(names: set[str]) -> str:
    for name in sorted(names):
        if name.endswith("/" + topics.JOINT_STATES.name):
            return name[: -len(topics.JOINT_STATES.name) - 1] or "/"
    for name in sorted(names):
        if "/" + views.TRACKING.name in name:
            return name[: name.index("/" + views.TRACKING.name)] or "/"
    return topics.DEFAULT_NAMESPACE


def load_bag(path: Path, play_all: bool = False) -> Bag:
    """Read ``path`` (see the module docstring)."""
    everything: list[Recorded] = []
    types: dict[str, tuple[str, str]] = {}
    for part in mcap_parts(path):
        with part.open("rb") as handle:
            for schema, channel, message in make_reader(handle).iter_messages(log_time_order=True):
                if schema is None:
                    continue
                types.setdefault(channel.topic, (schema.name, schema.data.decode("utf-8")))
                everything.append(Recorded(message.log_time, channel.topic, message.data))
    everything.sort(key=lambda m: m.log_time)
    namespace = _namespace(set(types))
    view_names = {t.resolve(namespace) for t in views.VIEW_TOPICS}
    wanted = set(types) if play_all else view_names | {topics.DIAGNOSTICS.name}
    played = [m for m in everything if m.topic in wanted]
    derived = not view_names & set(types)
    if derived:
        played = sorted(played + derive_views(everything, namespace, types), key=lambda m: m.log_time)
    if not played:
        raise PlaybackError(f"{path}: nothing to play (no views, no /diagnostics, no 1 kHz topics)")
    return Bag(played, {t: types[t] for t in {m.topic for m in played}}, derived)


def derive_views(
    messages: list[Recorded], namespace: str, types: dict[str, tuple[str, str]]
) -> list[Recorded]:
    """The envelope views of a bag without them, from its 1 kHz topics (what the controller would have
    published: r, x1, u, x4, x3 of each joint_states stamp the other four topics share)."""
    name = {t.name: t.resolve(namespace) for t in topics.ALL_TOPICS}
    by_stamp: dict[str, dict[int, float]] = {k: {} for k in ("r", "u", "x4", "x3")}
    pistons: list[tuple[int, int, float]] = []
    sources = {
        name[topics.REFERENCE.name]: ("r", "position"),
        name[topics.SERVOVALVE_COMMAND.name]: ("u", "effort"),
        name[topics.SPOOL.name]: ("x4", "position"),
    }
    for m in messages:
        if m.topic == name[topics.LOAD_PRESSURE.name]:
            p = cdr.decode_fluid_pressure(m.data)
            by_stamp["x3"][p.header.stamp.sec * 1_000_000_000 + p.header.stamp.nanosec] = p.fluid_pressure
        elif m.topic == name[topics.JOINT_STATES.name] or m.topic in sources:
            js = cdr.decode_joint_state(m.data)
            stamp = js.header.stamp.sec * 1_000_000_000 + js.header.stamp.nanosec
            if m.topic in sources:
                key, array = sources[m.topic]
                values = getattr(js, array)
                if values:
                    by_stamp[key][stamp] = values[0]
            elif js.position:
                pistons.append((m.log_time, stamp, js.position[0]))
    decimator = views.ViewDecimator()
    out: list[Recorded] = []
    log_time = 0
    newest = -1
    for log_time, stamp, x1 in pistons:
        if stamp <= newest:
            continue  # a sample sent again (lockstep's discovery) or out of order: the law stepped once
        try:
            r, u, x4, x3 = (by_stamp[k][stamp] for k in ("r", "u", "x4", "x3"))
        except KeyError:
            continue
        newest = stamp
        closed = decimator.add(stamp // 1_000_000_000 + (stamp % 1_000_000_000) * 1e-9, r, x1, u, x4, x3)
        for topic, data in closed or ():
            out.append(Recorded(log_time, topic.resolve(namespace), data))
    if decimator.has_samples():
        for topic, data in decimator.messages(decimator.close()):
            out.append(Recorded(log_time, topic.resolve(namespace), data))
    if out:
        for topic in views.ENVELOPE_TOPICS:
            types[topic.resolve(namespace)] = (topic.type_name, message_definition(topic.type_name)[0])
    return out


class Player:
    """Plays ``bag`` on ``server``'s channels in a thread of its own; play, pause, speed, seek."""

    def __init__(self, bag: Bag, speed: float = 1.0, exit_at_end: bool = False) -> None:
        self.bag = bag
        self.speed = speed
        self.exit_at_end = exit_at_end
        self._times = [m.log_time for m in bag.messages]
        self._lock = threading.Condition()
        self._index = 0
        self._position = bag.time_range[0]
        """Bag time [ns] of the playback head."""
        self._wall = 0.0
        self._status = PlaybackStatus.Paused
        self._commanded = False
        """A playback control request came: from now on only the client starts playback."""
        self.server: LiveServer | None = None
        self.finished = threading.Event()
        self.stop_event = threading.Event()
        self.played = 0

    def attach(self, server: LiveServer) -> None:
        """Advertise the bag's channels on ``server``."""
        self.server = server
        for topic, (type_name, definition) in sorted(self.bag.types.items()):
            server.add_channel(topic, type_name, definition)

    def state(self, request_id: str | None = None, did_seek: bool = False) -> PlaybackState:
        return PlaybackState(
            status=self._status,
            current_time=self._position,
            playback_speed=self.speed,
            did_seek=did_seek,
            request_id=request_id,
        )

    def on_request(self, request: PlaybackControlRequest) -> PlaybackState | None:
        """A playback control request of the Foxglove app (SDK thread): the new state."""
        with self._lock:
            self._commanded = True
            did_seek = request.seek_time is not None
            if request.seek_time is not None:
                start, end = self.bag.time_range
                self._position = min(max(request.seek_time, start), end)
                self._index = bisect.bisect_left(self._times, self._position)
            if request.playback_speed > 0:
                self.speed = request.playback_speed
            if request.playback_command is PlaybackCommand.Play:
                if self._index >= len(self._times):
                    self._index, self._position = 0, self.bag.time_range[0]
                self._status = PlaybackStatus.Playing
            else:
                self._status = PlaybackStatus.Paused
            self._wall = time.monotonic()
            self._lock.notify_all()
            return self.state(request.request_id, did_seek)

    def start_if_idle(self) -> None:
        """Start playing unless a client controls playback (a client subscribed): START_DELAY_S later, so
        that a client subscribing to several channels one after the other has them all from the start."""
        with self._lock:
            if not self._commanded and self._status is PlaybackStatus.Paused and self._index == 0:
                self._status = PlaybackStatus.Playing
                self._wall = time.monotonic() + START_DELAY_S
                self._lock.notify_all()

    def run(self) -> None:
        """The playback loop (until :attr:`stop_event`)."""
        assert self.server is not None
        server = self.server
        messages = self.bag.messages
        next_time_broadcast = 0.0
        while not self.stop_event.is_set():
            with self._lock:
                if self._status is not PlaybackStatus.Playing:
                    self._lock.wait(0.05)
                    continue
                now = time.monotonic()
                if now < self._wall:
                    self._lock.wait(self._wall - now)
                    continue
                head = self._position + round((now - self._wall) * self.speed * 1e9)
                self._wall = now
                self._position = head
                batch = []
                while self._index < len(messages) and messages[self._index].log_time <= head:
                    batch.append(messages[self._index])
                    self._index += 1
                ended = self._index >= len(messages)
                if ended:
                    self._status = PlaybackStatus.Ended
                    self._position = self.bag.time_range[1]
            for m in batch:
                server.log(m.topic, m.data, m.log_time)
            self.played += len(batch)
            if now >= next_time_broadcast or ended:
                server.server.broadcast_time(self._position)
                next_time_broadcast = now + 0.05
            if ended:
                server.server.broadcast_playback_state(self.state())
                self.finished.set()
                if self.exit_at_end:
                    return
            time.sleep(0.005)
