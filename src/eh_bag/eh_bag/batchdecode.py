"""Decode many messages of one control topic at once, exactly as the contract's parsers would.

A recorded topic repeats one layout: the same frame_id, names and array lengths, so the same bytes
but for the stamp and the values. For a batch of messages of one length, the first one is decoded
and parsed by the contract's own code (:func:`eh_bag.stream.parse_message`: :mod:`eh_msgs_py.cdr`
and :mod:`eh_msgs_py.conversions`); the value offsets follow from its layout (checked against its
decoded values), and every other message of the batch whose other bytes equal the first one's and
whose values pass the parser's checks (finite, within :class:`eh_msgs_py.conversions.SensorLimits`,
a valid stamp) is read with numpy. Everything else (another layout, a value the parser would
reject, big-endian data) goes through the per-message parser, so a rejection keeps its reason.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from eh_msgs_py import cdr
from eh_msgs_py import conversions as conv
from eh_msgs_py import topics as contract

Parsed = tuple[int, tuple[float, ...]] | str
Parser = Callable[[contract.Topic, Any, conv.SensorLimits], Parsed]


def _align(pos: int, size: int) -> int:
    return pos + (-(pos - 4) % size)


def _joint_offsets(view: Any) -> dict[str, list[int]]:
    """Byte offsets of each double of position, velocity, effort (little-endian layout of ``view``)."""
    pos = 16 + len(view.header.frame_id.encode("utf-8")) + 1
    pos = _align(pos, 4) + 4
    for name in view.name:
        pos = _align(pos, 4)
        pos += 4 + len(name.encode("utf-8")) + 1
    out: dict[str, list[int]] = {}
    for field in ("position", "velocity", "effort"):
        values = getattr(view, field)
        pos = _align(pos, 4) + 4
        if values:
            pos = _align(pos, 8)
        out[field] = [pos + 8 * i for i in range(len(values))]
        pos += 8 * len(values)
    return out


def _pressure_offsets(view: Any) -> dict[str, list[int]]:
    pos = _align(16 + len(view.header.frame_id.encode("utf-8")) + 1, 8)
    return {"fluid_pressure": [pos], "variance": [pos + 8]}


def _layout(topic: contract.Topic, raw: bytes) -> tuple[list[tuple[str, int]], list[int]] | None:
    """(value columns [(field, offset)] in the parser's order, the other offsets not compared) or None."""
    if raw[:2] != b"\x00\x01":
        return None
    try:
        if topic is contract.LOAD_PRESSURE:
            view: Any = cdr.decode_fluid_pressure(raw)
            offsets = _pressure_offsets(view)
            fields = ["fluid_pressure"]
        else:
            view = cdr.decode_joint_state(raw)
            offsets = _joint_offsets(view)
            fields = {
                contract.JOINT_STATES.name: ["position", "velocity"],
                contract.SPOOL.name: ["position", "velocity"],
                contract.SERVOVALVE_COMMAND.name: ["effort"],
                contract.REFERENCE.name: ["position"],
            }[topic.name]
    except cdr.CdrError:
        return None
    columns: list[tuple[str, int]] = []
    for field in fields:
        for i, offset in enumerate(offsets[field]):
            value = getattr(view, field)
            expected = value[i] if isinstance(value, tuple) else value
            if offset + 8 > len(raw):
                return None
            got = struct.unpack_from("<d", raw, offset)[0]
            if got != expected and not (math.isnan(expected) and math.isnan(got)):
                return None
            columns.append((field, offset))
    return columns, [4, 5, 6, 7, 8, 9, 10, 11]


def _bounds(topic: contract.Topic, columns: list[tuple[str, int]], limits: conv.SensorLimits) -> list[float]:
    if topic is contract.JOINT_STATES:
        by_field = {"position": limits.max_piston_position, "velocity": limits.max_piston_velocity}
    elif topic is contract.SPOOL:
        by_field = {"position": limits.max_spool_position, "velocity": limits.max_spool_velocity}
    elif topic is contract.SERVOVALVE_COMMAND:
        by_field = {"effort": limits.max_command}
    elif topic is contract.LOAD_PRESSURE:
        by_field = {"fluid_pressure": limits.max_load_pressure}
    else:
        bounds = [limits.max_reference_position] + [limits.max_reference_derivative] * 4
        return bounds[: len(columns)]
    return [by_field[field] for field, _ in columns]


def _width(topic: contract.Topic) -> int:
    return {
        contract.JOINT_STATES.name: 2,
        contract.SPOOL.name: 2,
        contract.SERVOVALVE_COMMAND.name: 1,
        contract.LOAD_PRESSURE.name: 1,
        contract.REFERENCE.name: 5,
    }[topic.name]


def decode_batch(
    topic: contract.Topic, raws: Sequence[bytes], limits: conv.SensorLimits, parse: Parser
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], list[str | None]]:
    """(header stamps [ns], values (n x width), per message None or its rejection reason); a rejected
    message's row is NaN. ``parse`` is the per-message parser (the reference of the result)."""
    n = len(raws)
    width = _width(topic)
    stamps = np.zeros(n, dtype=np.int64)
    values = np.full((n, width), math.nan)
    reasons: list[str | None] = [None] * n
    done = np.zeros(n, dtype=bool)
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=n)
    for length in np.unique(lengths):
        index = np.flatnonzero(lengths == length)
        if index.size < 8:
            continue
        first = bytes(raws[int(index[0])])
        reference = parse(topic, first, limits)
        layout = _layout(topic, first) if not isinstance(reference, str) else None
        if layout is None:
            continue
        columns, stamp_bytes = layout
        block = np.frombuffer(b"".join(bytes(raws[int(i)]) for i in index), dtype=np.uint8).reshape(
            -1, int(length)
        )
        varying = np.zeros(int(length), dtype=bool)
        varying[stamp_bytes] = True
        for _, offset in columns:
            varying[offset : offset + 8] = True
        fixed = ~varying
        same = (block[:, fixed] == block[0, fixed]).all(axis=1)
        sec = block[:, 4:8].copy().view("<i4").ravel().astype(np.int64)
        nanosec = block[:, 8:12].copy().view("<u4").ravel().astype(np.int64)
        ok = same & (nanosec < 1_000_000_000)
        table = np.column_stack([block[:, o : o + 8].copy().view("<f8").ravel() for _, o in columns])
        bounds = np.asarray(_bounds(topic, columns, limits))
        ok &= np.isfinite(table).all(axis=1) & (np.abs(table) <= bounds).all(axis=1)
        rows = index[ok]
        stamps[rows] = sec[ok] * 1_000_000_000 + nanosec[ok]
        filled = np.full((rows.size, width), math.nan)
        filled[:, : table.shape[1]] = table[ok]
        values[rows] = filled
        done[rows] = True
    for i in np.flatnonzero(~done):
        parsed = parse(topic, raws[int(i)], limits)
        if isinstance(parsed, str):
            reasons[int(i)] = parsed
            continue
        stamps[i] = parsed[0]
        values[i] = parsed[1]
    return stamps, values, reasons
