"""Open a recorded bag safely and decode the run it holds into arrays.

Every failure to open or read (missing folder, no or corrupt
``metadata.yaml``, a missing, truncated or corrupt MCAP part, an undecodable
type) becomes one :class:`eh_bag.storage.BagError` whose message names the
file and the problem. Messages go through the contract's own conversions
(:mod:`eh_msgs_py.conversions`, the code the controller node uses), so a
value the node would reject is counted as rejected here too, never used.
"""

from __future__ import annotations

import math
import struct
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from backports.zstd import ZstdError
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from tqdm import tqdm

from eh_bag.storage import BagError, read_metadata
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics as contract

FloatArray = npt.NDArray[np.float64]
PROGRESS_MIN_MESSAGES = 100_000
"""Bags with at least this many messages show a progress bar (on a terminal)."""

CORRUPTION_ERRORS = (ReaderError, AnyReaderError, ZstdError, EOFError, struct.error, RuntimeError)
"""What rosbags (and the decompressors under it) raise on damaged chunks: lz4 raises RuntimeError."""

CONTROL_TOPICS = (contract.JOINT_STATES, contract.LOAD_PRESSURE, contract.SPOOL, contract.SERVOVALVE_COMMAND)
ANALYSED_TOPICS = (*CONTROL_TOPICS, contract.REFERENCE, contract.DIAGNOSTICS)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def check_parts(folder: Path, info: dict[str, Any]) -> list[Path]:
    """The MCAP parts ``metadata.yaml`` lists; BagError naming a missing or unfinished one."""
    if info.get("storage_identifier") != "mcap":
        raise BagError(
            f"{folder / 'metadata.yaml'}: storage {info.get('storage_identifier')!r}, expected mcap"
        )
    parts = [folder / Path(str(p)).name for p in info.get("relative_file_paths") or []]
    if not parts:
        raise BagError(f"{folder / 'metadata.yaml'}: lists no bag file")
    for part in parts:
        if not part.is_file():
            raise BagError(f"{part}: missing (listed in metadata.yaml)")
        with part.open("rb") as stream:
            head = stream.read(8)
            if head != b"\x89MCAP0\r\n":
                raise BagError(f"{part}: not an MCAP file (bad magic {head!r})")
            stream.seek(-8, 2)
            if stream.read(8) != b"\x89MCAP0\r\n":
                raise BagError(
                    f"{part}: truncated or unfinished MCAP file (no footer); run `eh-bag recover {folder}`"
                )
    return parts


@contextmanager
def open_bag(path: Path | str) -> Iterator[AnyReader]:
    """An open rosbags AnyReader on the bag folder ``path``; BagError (one line) if it cannot be read."""
    folder = Path(path)
    info = read_metadata(folder)
    check_parts(folder, info)
    if info.get("message_count") == 0:
        # rosbags refuses a bag without connections ("no type definitions"); say what it is.
        raise BagError(f"{folder}: holds no messages (its recorder stopped before any arrived)")
    reader = AnyReader([folder])
    try:
        reader.open()
    except (AnyReaderError, ReaderError, OSError, KeyError, ValueError) as err:
        raise BagError(f"{folder}: cannot open ({_one_line(str(err))})") from None
    try:
        yield reader
    except CORRUPTION_ERRORS as err:
        raise BagError(f"{folder}: corrupt data ({type(err).__name__}: {_one_line(str(err))})") from None
    finally:
        reader.close()


def namespace_of(reader: AnyReader) -> str:
    """The contract namespace of a bag: the one under which ``joint_states`` (or any control topic) lies."""
    suffixes = [f"/{t.name}" for t in (*CONTROL_TOPICS, contract.REFERENCE)]
    # The prefix under which most of them lie: a ros2_control rig's own /joint_states, recorded
    # beside the loop's /eh/joint_states (eh_bringup.ros2_control), is not the loop's.
    found: dict[str, int] = {}
    for connection in reader.connections:
        for suffix in suffixes:
            if connection.topic.endswith(suffix):
                prefix = connection.topic[: -len(suffix)] or "/"
                found[prefix] = found.get(prefix, 0) + 1
    return max(found, key=found.__getitem__) if found else contract.DEFAULT_NAMESPACE


def progress_bar(total: int, description: str) -> Any:
    """A tqdm bar on stderr for long bags (hidden when stderr is not a terminal)."""
    return tqdm(
        total=total,
        desc=description,
        unit="msg",
        unit_scale=True,
        file=sys.stderr,
        disable=None if total >= PROGRESS_MIN_MESSAGES else True,
        leave=False,
    )


@dataclass
class Series:
    """One decoded topic: header stamps [s] since the run's :attr:`RunData.stamp_origin_ns`, receive
    (log) times [ns], and named value columns."""

    stamp: FloatArray
    log_ns: npt.NDArray[np.int64]
    values: dict[str, FloatArray]

    def __len__(self) -> int:
        return int(self.stamp.size)


@dataclass
class DiagnosticsRecord:
    """One status of one /diagnostics message, with its header stamp [s] (since the run's
    :attr:`RunData.stamp_origin_ns`, as the series' stamps) and receive time [ns]."""

    stamp: float
    log_ns: int
    report: diag.StatusReport


@dataclass
class RunData:
    """What a bag holds about a run of the loop (see :func:`load_run`)."""

    folder: Path
    namespace: str
    series: dict[str, Series] = field(default_factory=dict)
    diagnostics: list[DiagnosticsRecord] = field(default_factory=list)
    topic_counts: dict[str, int] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    rejected: dict[str, dict[str, int]] = field(default_factory=dict)
    stamp_origin_ns: int = 0
    """What every stamp of the run counts from [ns of ROS time]: 0 for sim time (a lockstep bag),
    the whole second before the first sample for ROS (system) time. Stamps near 1.8e9 s resolve
    only 2.4e-7 s as float seconds, too coarse for 1 ms periods (the replayed law got a sample time
    of 0.99993 ms); counted from the origin they keep their integer nanoseconds."""

    def controller_status(self) -> list[DiagnosticsRecord]:
        """The controller's own /diagnostics statuses, in receive order."""
        return [d for d in self.diagnostics if d.report.name == diag.CONTROLLER_STATUS]

    def latest_value(self, key: str) -> str | None:
        """The last value the controller reported for ``key`` on /diagnostics, if any."""
        for record in reversed(self.controller_status()):
            if key in record.report.values:
                return record.report.values[key]
        return None


def _columns(topic: contract.Topic) -> tuple[str, ...]:
    return {
        contract.JOINT_STATES.name: ("x1", "x2"),
        contract.LOAD_PRESSURE.name: ("x3",),
        contract.SPOOL.name: ("x4", "x5"),
        contract.SERVOVALVE_COMMAND.name: ("u",),
        contract.REFERENCE.name: contract.REFERENCE_NAMES,
    }[topic.name]


def _parse(topic: contract.Topic, msg: Any, limits: conv.SensorLimits) -> tuple[float, ...] | str:
    """The values of a control-topic message (its stamp is read from the header as integer
    nanoseconds by :func:`load_run`), or the rejection reason."""
    if topic is contract.JOINT_STATES:
        piston = conv.parse_piston(msg, limits)
        if isinstance(piston, conv.Rejection):
            return piston.reason
        return piston.position, math.nan if piston.velocity is None else piston.velocity
    if topic is contract.LOAD_PRESSURE:
        pressure = conv.parse_load_pressure(msg, limits)
        if isinstance(pressure, conv.Rejection):
            return pressure.reason
        return (pressure.load_pressure,)
    if topic is contract.SPOOL:
        spool = conv.parse_spool(msg, limits)
        if isinstance(spool, conv.Rejection):
            return spool.reason
        return spool.position, math.nan if spool.velocity is None else spool.velocity
    if topic is contract.SERVOVALVE_COMMAND:
        command = conv.parse_command(msg, limits)
        if isinstance(command, conv.Rejection):
            return command.reason
        return (command.u,)
    reference = conv.parse_reference(msg, limits)
    if isinstance(reference, conv.Rejection):
        return reference.reason
    return reference.r, reference.r_d1, reference.r_d2, reference.r_d3, reference.r_d4


def select_connections(
    reader: Any,
    topics: Sequence[contract.Topic],
    namespace: str,
    topic_counts: dict[str, int],
    missing: list[str],
    problems: list[str],
) -> tuple[dict[str, contract.Topic], list[Any]]:
    """The bag's connections of ``topics`` (resolved in ``namespace``) recorded with the contract's
    type: {topic name: topic} and the connections. Counts every topic's messages into
    ``topic_counts``; a topic absent or empty goes to ``missing``, one of another type to ``problems``
    and ``missing`` (skipped). Both readers (:func:`load_run`, :mod:`eh_bag.stream`) select so."""
    by_topic: dict[str, list[Any]] = {}
    for connection in reader.connections:
        by_topic.setdefault(connection.topic, []).append(connection)
        topic_counts[connection.topic] = topic_counts.get(connection.topic, 0) + connection.msgcount
    wanted: dict[str, contract.Topic] = {}
    connections = []
    for topic in topics:
        name = topic.resolve(namespace)
        found = by_topic.get(name, [])
        good = [c for c in found if c.msgtype == topic.type_name]
        if not found or not any(c.msgcount for c in found):
            missing.append(name)
        elif not good:
            types = sorted({c.msgtype for c in found})
            problems.append(f"{name}: type {', '.join(types)}, expected {topic.type_name}; skipped")
            missing.append(name)
        else:
            wanted[name] = topic
            connections.extend(good)
    return wanted, connections


def load_run(
    path: Path | str, topics: Sequence[contract.Topic] = ANALYSED_TOPICS, progress: bool = True
) -> RunData:
    """Decode the control topics and /diagnostics of a bag into :class:`RunData`.

    Topics that are absent, or recorded with another type than the
    contract's, are listed in ``missing`` / ``problems`` and skipped; the
    rest is decoded. Raises BagError when the bag cannot be read at all.
    """
    folder = Path(path)
    limits = conv.SensorLimits()
    with open_bag(folder) as reader:
        namespace = namespace_of(reader)
        run = RunData(folder, namespace)
        wanted, connections = select_connections(
            reader, topics, namespace, run.topic_counts, run.missing, run.problems
        )
        rows: dict[str, list[tuple[float, ...]]] = {name: [] for name in wanted}
        stamps: dict[str, list[int]] = {name: [] for name in wanted}
        logs: dict[str, list[int]] = {name: [] for name in wanted}
        diagnostics: list[tuple[int, int, diag.StatusReport]] = []
        total = sum(c.msgcount for c in connections)
        bar = progress_bar(total if progress else 0, f"reading {folder.name}")
        for connection, log_ns, raw in reader.messages(connections=connections):
            bar.update(1)
            topic = wanted[connection.topic]
            try:
                msg: Any = reader.deserialize(raw, connection.msgtype)
            except Exception as err:  # rosbags raises assorted errors on bytes that do not decode
                _count(run, connection.topic, f"undecodable ({type(err).__name__})")
                continue
            stamp_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            if topic is contract.DIAGNOSTICS:
                diagnostics.extend((stamp_ns, log_ns, r) for r in diag.parse_diagnostics(msg))
                continue
            parsed = _parse(topic, msg, limits)
            if isinstance(parsed, str):
                _count(run, connection.topic, parsed)
                continue
            rows[connection.topic].append(parsed)
            stamps[connection.topic].append(stamp_ns)
            logs[connection.topic].append(log_ns)
        bar.close()
    run.stamp_origin_ns = stamp_origin_ns([min(stamps[name]) for name in wanted if stamps[name]])
    origin = run.stamp_origin_ns
    run.diagnostics = [DiagnosticsRecord((ns - origin) * 1e-9, log, r) for ns, log, r in diagnostics]
    for name, topic in wanted.items():
        if topic is contract.DIAGNOSTICS:
            continue
        table = np.asarray(rows[name], dtype=float).reshape(-1, len(_columns(topic)))
        run.series[topic.name] = Series(
            ((np.asarray(stamps[name], dtype=np.int64) - origin) * 1e-9).astype(np.float64),
            np.asarray(logs[name], dtype=np.int64),
            {col: table[:, i].copy() for i, col in enumerate(_columns(topic))},
        )
    return run


SIM_TIME_LIMIT_NS = 10**15
"""Stamps below this (11.6 days) are sim time and count from 0; above it, ROS (system) time."""


def stamp_origin_ns(first_stamps_ns: Sequence[int]) -> int:
    """:attr:`RunData.stamp_origin_ns` for the first stamps of the run's topics [ns]."""
    first = min(first_stamps_ns, default=0)
    return 0 if first < SIM_TIME_LIMIT_NS else first // 1_000_000_000 * 1_000_000_000


def _count(run: RunData, topic: str, reason: str) -> None:
    per_topic = run.rejected.setdefault(topic, {})
    per_topic[reason] = per_topic.get(reason, 0) + 1
