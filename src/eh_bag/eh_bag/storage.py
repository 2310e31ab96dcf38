"""rosbag2 bag folders with MCAP storage: writing, splitting, metadata, recovery.

A bag is a folder ``NAME/`` holding ``metadata.yaml`` and the parts
``NAME_0.mcap``, ``NAME_1.mcap``, ... (the names rosbag2 gives split bags,
so ``ros2 bag info/play`` find every part). Each MCAP file uses the ``ros2``
profile as rosbag2's own MCAP plugin writes it: ``ros2msg`` schemas named
``pkg/msg/Type``, ``cdr`` channels whose metadata carries the publishers'
``offered_qos_profiles`` (YAML) and ``topic_type_hash`` (RIHS01), log time
= receive time and publish time = the publisher's source time, both in
nanoseconds since the epoch.

Crash safety: the pending chunk is closed and handed to the operating
system at least every ``flush_period_s`` (default 0.5 s), so a recorder
killed with SIGKILL loses at most that much; :func:`recover_bag` rewrites
each part that lacks its summary (or is cut in the middle of a record) from
its complete chunks and regenerates ``metadata.yaml`` from what the files
really contain. This module imports no rclpy: the recorder node feeds it
raw CDR bytes, and the CLI uses it without ROS.
"""

from __future__ import annotations

import contextlib
import io
import os
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import Stores, get_typestore

ROSBAG2_VERSION = 9
"""metadata.yaml format version written (rosbag2 of Jazzy reads and writes 9)."""

ROS_DISTRO = "jazzy"
NS_PER_S = 1_000_000_000

COMPRESSIONS = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


FLEET_METADATA = "eh_bag"
"""Name of the MCAP metadata record holding the recorder's custom data (rig_id, namespace, ...)."""


class BagError(Exception):
    """A bag that cannot be written, read or recovered; the message names the file and the problem."""


class BagExistsError(BagError):
    """The target bag folder exists already: a recorder never overwrites a bag."""


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic: name, ROS type ``pkg/msg/Type``, offered QoS of its publishers, RIHS01 hash."""

    name: str
    type_name: str
    offered_qos: tuple[Qos, ...] = ()
    type_hash: str = ""


@dataclass
class FilePart:
    """Statistics of one MCAP part of a bag (times in ns since the epoch)."""

    path: Path
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0

    def add(self, log_time_ns: int) -> None:
        """Account for one message received at ``log_time_ns``."""
        if self.message_count == 0 or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        self.end_ns = max(self.end_ns, log_time_ns)
        self.message_count += 1


_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def message_definition(type_name: str) -> tuple[str, str]:
    """(``ros2msg`` definition text with dependencies, RIHS01 hash) of a Jazzy type.

    Raises BagError for a type the Jazzy type store does not know.
    """
    try:
        definition, _ = _TYPESTORE.generate_msgdef(type_name, ros_version=2)
        return definition, _TYPESTORE.hash_rihs01(type_name)
    except Exception as err:  # rosbags raises several types for unknown names
        raise BagError(f"unknown message type {type_name!r}: {err}") from None


def qos_yaml(profiles: Sequence[Qos]) -> str:
    """Offered QoS profiles as the YAML string rosbag2 stores in MCAP channel metadata."""
    return yaml.safe_dump(dump_qos_v9(list(profiles)), default_flow_style=False).strip() if profiles else ""


def metadata_document(
    bag_name: str,
    topics: Sequence[TopicInfo],
    topic_counts: Sequence[int],
    parts: Sequence[FilePart],
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The ``metadata.yaml`` mapping (rosbag2 version 9) of a bag with these topics and parts."""
    del bag_name  # part paths already carry the bag's name
    counted = [p for p in parts if p.message_count]
    start = min((p.start_ns for p in counted), default=0)
    end = max((p.end_ns for p in counted), default=0)
    return {
        "rosbag2_bagfile_information": {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [p.path.name for p in parts],
            "duration": {"nanoseconds": max(0, end - start)},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(p.message_count for p in parts),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": dump_qos_v9(list(t.offered_qos)),
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": n,
                }
                for t, n in zip(topics, topic_counts, strict=True)
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [
                {
                    "path": p.path.name,
                    "starting_time": {"nanoseconds_since_epoch": p.start_ns},
                    "duration": {"nanoseconds": max(0, p.end_ns - p.start_ns)},
                    "message_count": p.message_count,
                }
                for p in parts
            ],
            "custom_data": custom_data or None,
            "ros_distro": ROS_DISTRO,
        }
    }


def write_metadata(folder: Path, document: dict[str, Any]) -> None:
    """Replace ``folder/metadata.yaml`` atomically (a crash leaves the old or the new file)."""
    tmp = folder / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(document, default_flow_style=False, sort_keys=False), encoding="utf-8")
    tmp.replace(folder / "metadata.yaml")


def new_bag_folder(path: Path) -> Path:
    """Create the bag folder ``path``; BagExistsError if anything is there already."""
    if path.exists():
        raise BagExistsError(f"{path}: exists already, not overwriting a bag (choose another output)")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        path.mkdir()
    except FileExistsError:
        raise BagExistsError(
            f"{path}: exists already, not overwriting a bag (choose another output)"
        ) from None
    return path


class _McapPart:
    """One open MCAP part: channels are registered in it on first use."""

    def __init__(
        self,
        path: Path,
        compression: CompressionType,
        chunk_size: int,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = path
        self.stream = path.open("xb")
        self.writer = Writer(self.stream, chunk_size=chunk_size, compression=compression)
        self.writer.start(profile="ros2", library="eh_bag")
        if custom_data:
            # The fleet's filing data (rig_id, start, version, hash) at the head of every part: there
            # before the first message, so a part a killed recorder left still has it.
            self.writer.add_metadata(FLEET_METADATA, dict(custom_data))
        self.schema_ids: dict[str, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.stats = FilePart(path)

    def channel(self, index: int, topic: TopicInfo) -> int:
        """MCAP channel id of topic ``index`` in this part, registering schema and channel once."""
        channel_id = self.channel_ids.get(index)
        if channel_id is None:
            schema_id = self.schema_ids.get(topic.type_name)
            if schema_id is None:
                definition, _ = message_definition(topic.type_name)
                schema_id = self.writer.register_schema(topic.type_name, "ros2msg", definition.encode())
                self.schema_ids[topic.type_name] = schema_id
            channel_id = self.writer.register_channel(
                topic.name,
                "cdr",
                schema_id,
                {"offered_qos_profiles": qos_yaml(topic.offered_qos), "topic_type_hash": topic.type_hash},
            )
            self.channel_ids[index] = channel_id
        return channel_id

    def size(self) -> int:
        """Bytes written to the file so far (the pending chunk not included)."""
        return self.stream.tell()

    def close(self, serialized_metadata: str) -> None:
        """Write the summary (and rosbag2's metadata record) and close the file."""
        self.writer.flush()  # the last chunk first: rosbag2 puts its metadata record after the data
        self.writer.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata})
        self.writer.finish()
        self.stream.flush()
        os.fsync(self.stream.fileno())
        self.stream.close()


@dataclass
class WriterOptions:
    """How a :class:`BagWriter` writes.

    split_duration_s: start a new part after this much receive time [s]; 0 = never.
    split_size_bytes: start a new part once a part reaches this size [B]; 0 = never.
    flush_period_s: close the pending chunk and hand it to the OS at least this often [s].
    qos_wait_s: longest a topic's first messages wait for its publishers' QoS [s]; with
        the flush period it bounds what a crash can lose (their sum is at most 1 s).
    compression: chunk compression, one of ``none``, ``zstd``, ``lz4``.
    chunk_size: close a chunk when it reaches this many bytes [B] even before the flush period.
    """

    split_duration_s: float = 0.0
    split_size_bytes: int = 0
    flush_period_s: float = 0.5
    qos_wait_s: float = 0.4
    compression: str = "zstd"
    chunk_size: int = 1 << 20
    custom_data: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.split_duration_s < 0 or self.split_size_bytes < 0:
            raise ValueError("split_duration_s and split_size_bytes must be >= 0 (0 disables splitting)")
        if not (
            self.flush_period_s > 0 and self.qos_wait_s >= 0 and self.flush_period_s + self.qos_wait_s <= 1.0
        ):
            raise ValueError(
                "need flush_period_s > 0, qos_wait_s >= 0, flush_period_s + qos_wait_s <= 1 s "
                "(a crash may lose at most one second)"
            )
        if self.compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, got {self.compression!r}")
        if self.chunk_size <= 0:
            raise ValueError("chunk_size must be > 0")


class BagWriter:
    """Write raw CDR messages into a new rosbag2 MCAP bag folder (not thread safe: one writer thread).

    ``add_topic`` before writing; ``write`` with the receive time as log time;
    ``tick`` regularly (it flushes on the flush period even when no message
    comes); ``close`` writes summaries and the final ``metadata.yaml``.
    """

    def __init__(self, path: Path | str, options: WriterOptions | None = None) -> None:
        self.folder = new_bag_folder(Path(path))
        self.options = options or WriterOptions()
        self.topics: list[TopicInfo] = []
        self.topic_counts: list[int] = []
        self.parts: list[FilePart] = []
        self._part: _McapPart | None = None
        self._held: dict[int, list[tuple[int, bytes, int]]] = {}
        self._held_since: dict[int, float] = {}
        self._last_flush = time.monotonic()
        self._open_part()

    @property
    def name(self) -> str:
        """The bag's name (its folder's name)."""
        return self.folder.name

    def add_topic(self, topic: TopicInfo, await_qos: bool = False) -> int:
        """Declare a topic; returns its index for :meth:`write`.

        With ``await_qos`` (and no QoS in ``topic``) its messages are held
        until :meth:`set_offered_qos` gives the publishers' QoS, or for at most
        ``qos_wait_s``: the QoS is part of the channel in every part and of
        metadata.yaml, and readers (rosbags) match the two, so it is fixed
        once, before the topic's first message is written.
        """
        message_definition(topic.type_name)  # fail now on an unknown type, not at the first message
        self.topics.append(topic)
        self.topic_counts.append(0)
        index = len(self.topics) - 1
        if await_qos and not topic.offered_qos:
            self._held[index] = []
        return index

    def set_offered_qos(self, index: int, offered_qos: Sequence[Qos]) -> bool:
        """Fix the publishers' offered QoS of topic ``index``; False if it was fixed already."""
        if index not in self._held:
            return False
        topic = self.topics[index]
        self.topics[index] = TopicInfo(topic.name, topic.type_name, tuple(offered_qos), topic.type_hash)
        self._release(index)
        return True

    def write(self, index: int, log_time_ns: int, data: bytes, publish_time_ns: int = 0) -> None:
        """Append one serialized message of topic ``index`` received at ``log_time_ns``."""
        held = self._held.get(index)
        if held is not None:
            if not held:
                self._held_since[index] = time.monotonic()
            held.append((log_time_ns, data, publish_time_ns))
            return
        self._write_now(index, log_time_ns, data, publish_time_ns)

    def tick(self) -> None:
        """Release topics that waited ``qos_wait_s`` for their QoS; flush if the flush period has passed."""
        now = time.monotonic()
        for index, since in list(self._held_since.items()):
            if now - since >= self.options.qos_wait_s:
                self._release(index)
        if self._part is not None and now - self._last_flush >= self.options.flush_period_s:
            self._part.writer.flush()
            self._last_flush = now

    def _release(self, index: int) -> None:
        self._held_since.pop(index, None)
        for log_time_ns, data, publish_time_ns in self._held.pop(index, []):
            self._write_now(index, log_time_ns, data, publish_time_ns)

    def _write_now(self, index: int, log_time_ns: int, data: bytes, publish_time_ns: int) -> None:
        part = self._part
        assert part is not None, "bag closed"
        if self._should_split(part, log_time_ns):
            self._rotate()
            part = self._part
            assert part is not None
        channel_id = part.channel(index, self.topics[index])
        part.writer.add_message(channel_id, log_time_ns, data, publish_time_ns or log_time_ns)
        part.stats.add(log_time_ns)
        self.topic_counts[index] += 1

    def close(self) -> None:
        """Finish the open part (summary, metadata record) and write the final metadata.yaml."""
        if self._part is None:
            return
        for index in list(self._held):
            self._release(index)
        self._finish_part()
        write_metadata(self.folder, self._metadata())

    def _metadata(self) -> dict[str, Any]:
        return metadata_document(
            self.name, self.topics, self.topic_counts, self.parts, self.options.custom_data
        )

    def _should_split(self, part: _McapPart, log_time_ns: int) -> bool:
        if not part.stats.message_count:
            return False
        opts = self.options
        by_time = (
            opts.split_duration_s > 0
            and log_time_ns - part.stats.start_ns >= opts.split_duration_s * NS_PER_S
        )
        by_size = opts.split_size_bytes > 0 and part.size() >= opts.split_size_bytes
        return by_time or by_size

    def _open_part(self) -> None:
        path = self.folder / f"{self.name}_{len(self.parts)}.mcap"
        self._part = _McapPart(
            path, COMPRESSIONS[self.options.compression], self.options.chunk_size, self.options.custom_data
        )
        self.parts.append(self._part.stats)
        # Listed from the start, so a crashed bag still names all its parts.
        write_metadata(self.folder, self._metadata())

    def _finish_part(self) -> None:
        part, self._part = self._part, None
        assert part is not None
        part.close(yaml.safe_dump(self._metadata()["rosbag2_bagfile_information"], sort_keys=False))

    def _rotate(self) -> None:
        self._finish_part()
        self._open_part()
        self._last_flush = time.monotonic()


# --- recovery -------------------------------------------------------------


@dataclass
class RecoveryResult:
    """What :func:`recover_bag` did to one part."""

    path: Path
    rewritten: bool
    messages: int
    problem: str = ""


@dataclass
class _ScannedPart:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    complete: bool = False
    problem: str = ""


def _scan(path: Path) -> _ScannedPart:
    """Every record of ``path`` up to the first damaged one (complete chunks only)."""
    scanned = _ScannedPart()
    with path.open("rb") as stream:
        try:
            for record in StreamReader(stream, record_size_limit=1 << 30).records:
                if isinstance(record, Schema):
                    scanned.schemas[record.id] = record
                elif isinstance(record, Channel):
                    scanned.channels[record.id] = record
                elif isinstance(record, Message):
                    scanned.messages.append(record)
            scanned.complete = True
        # struct.error: the stream reader's answer to a record cut short.
        except (McapError, EOFError, ValueError, struct.error, OSError) as err:
            scanned.problem = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
    return scanned


def _has_summary(path: Path) -> bool:
    try:
        with path.open("rb") as stream:
            return make_reader(stream).get_summary() is not None
    except (McapError, EOFError, ValueError, struct.error, OSError):
        return False


def _rewrite(path: Path, scanned: _ScannedPart) -> None:
    tmp = path.with_name(path.name + ".recovering")
    with tmp.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="eh_bag recover")
        schema_ids = {
            old: writer.register_schema(s.name, s.encoding, s.data)
            for old, s in sorted(scanned.schemas.items())
        }
        channel_ids = {
            old: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
            )
            for old, c in sorted(scanned.channels.items())
        }
        for m in scanned.messages:
            if m.channel_id in channel_ids:
                writer.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    tmp.replace(path)


def _part_listing(folder: Path) -> list[Path]:
    """The parts a bag folder names in metadata.yaml, else its ``*.mcap`` files in split order."""
    meta = folder / "metadata.yaml"
    with contextlib.suppress(OSError, yaml.YAMLError, KeyError, TypeError):
        info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        listed = [folder / Path(p).name for p in info["relative_file_paths"]]
        if listed and all(p.exists() for p in listed):
            return listed

    def order(p: Path) -> tuple[int, str]:
        stem = p.stem.rsplit("_", 1)
        return (int(stem[1]), p.name) if len(stem) == 2 and stem[1].isdigit() else (-1, p.name)

    return sorted(folder.glob("*.mcap"), key=order)


def recover_bag(folder: Path | str, progress: Callable[[str], None] | None = None) -> list[RecoveryResult]:
    """Make a bag left by a killed recorder readable again; returns what was done per part.

    Parts with a valid summary are kept as they are; a part without one
    (or cut mid-record) is rewritten from its complete records. Then
    ``metadata.yaml`` is regenerated from the parts' real contents.
    Raises BagError when there is no bag or no MCAP part to recover.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise BagError(f"{folder}: no such bag folder")
    parts = _part_listing(folder)
    if not parts:
        raise BagError(f"{folder}: no .mcap file in the bag folder, nothing to recover")
    try:  # the recorder's custom data (rig_id, start, ...) survives the regeneration
        custom = read_metadata(folder).get("custom_data") or None
    except BagError:
        custom = None
    results: list[RecoveryResult] = []
    topics: dict[str, TopicInfo] = {}
    counts: dict[str, int] = {}
    stats: list[FilePart] = []
    for path in parts:
        if progress:
            progress(f"scanning {path.name}")
        intact = _has_summary(path)
        scanned = _scan(path)
        if not intact:
            _rewrite(path, scanned)
        results.append(RecoveryResult(path, not intact, len(scanned.messages), scanned.problem))
        part = FilePart(path)
        for channel in scanned.channels.values():
            schema = scanned.schemas.get(channel.schema_id)
            if channel.topic not in topics:
                qos_text = channel.metadata.get("offered_qos_profiles", "")
                topics[channel.topic] = TopicInfo(
                    channel.topic,
                    schema.name if schema else "",
                    tuple(parse_qos(qos_text)) if qos_text else (),
                    channel.metadata.get("topic_type_hash", ""),
                )
                counts[channel.topic] = 0
        for m in scanned.messages:
            owner = scanned.channels.get(m.channel_id)
            if owner is not None:
                counts[owner.topic] += 1
                part.add(m.log_time)
        stats.append(part)
    names = list(topics)
    write_metadata(
        folder,
        metadata_document(folder.name, [topics[n] for n in names], [counts[n] for n in names], stats, custom),
    )
    return results


def read_metadata(folder: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag folder; BagError naming the problem."""
    meta = folder / "metadata.yaml"
    if not folder.exists():
        raise BagError(f"{folder}: no such bag")
    if not folder.is_dir():
        raise BagError(f"{folder}: not a bag folder (a rosbag2 bag is a folder with metadata.yaml)")
    if not meta.exists():
        raise BagError(
            f"{meta}: missing (not a rosbag2 bag, or the recorder died first: try `eh-bag recover`)"
        )
    try:
        doc = yaml.safe_load(io.StringIO(meta.read_text(encoding="utf-8")))
        info = doc["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("rosbag2_bagfile_information is not a mapping")
        return info
    except (yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError) as err:
        raise BagError(f"{meta}: corrupt metadata ({type(err).__name__}: {err})".replace("\n", " ")) from None
