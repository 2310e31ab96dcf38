"""``eh-bag info``: parts, topics, types, counts, rates, duration and gaps of a bag.

Rates and gaps come from the receive (log) times; nothing is decoded. A
gap is an interval between two consecutive messages of a topic longer than
:data:`GAP_FACTOR` times that topic's median interval (and at least
:data:`GAP_MIN_S`), e.g. a stalled publisher or a dropped stretch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eh_bag.bagread import check_parts, open_bag, progress_bar
from eh_bag.storage import NS_PER_S, read_metadata

GAP_FACTOR = 10.0
GAP_MIN_S = 0.01


@dataclass
class TopicSummary:
    """Receive-time statistics of one topic."""

    name: str
    type_name: str
    count: int
    rate_hz: float
    first_s: float
    last_s: float
    gaps: int
    longest_gap_s: float
    longest_gap_at_s: float
    reliability: str


def _summary(name: str, type_name: str, times: np.ndarray, start_ns: int, reliability: str) -> TopicSummary:
    count = int(times.size)
    if count == 0:
        return TopicSummary(name, type_name, 0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, reliability)
    times = np.sort(times)
    span = (times[-1] - times[0]) / NS_PER_S
    rate = (count - 1) / span if span > 0 else 0.0
    gaps, longest, at = 0, 0.0, 0.0
    if count > 2:
        intervals = np.diff(times) / NS_PER_S
        threshold = max(GAP_FACTOR * float(np.median(intervals)), GAP_MIN_S)
        gaps = int(np.count_nonzero(intervals > threshold))
        worst = int(np.argmax(intervals))
        longest = float(intervals[worst])
        at = (times[worst] - start_ns) / NS_PER_S
    return TopicSummary(
        name,
        type_name,
        count,
        rate,
        (times[0] - start_ns) / NS_PER_S,
        (times[-1] - start_ns) / NS_PER_S,
        gaps,
        longest,
        at,
        reliability,
    )


def bag_info(bag: Path | str, progress: bool = True) -> dict[str, Any]:
    """The summary of ``bag`` as a mapping (see :func:`format_info`); BagError if unreadable."""
    folder = Path(bag)
    meta = read_metadata(folder)
    parts = check_parts(folder, meta)
    with open_bag(folder) as reader:
        times: dict[str, list[int]] = {}
        types: dict[str, str] = {}
        reliability: dict[str, str] = {}
        for connection in reader.connections:
            times.setdefault(connection.topic, [])
            types[connection.topic] = connection.msgtype
            offered = getattr(connection.ext, "offered_qos_profiles", [])
            reliability[connection.topic] = (
                ",".join(sorted({q.reliability.name.lower() for q in offered})) or "?"
            )
        bar = progress_bar(
            sum(c.msgcount for c in reader.connections) if progress else 0, f"scanning {folder.name}"
        )
        for connection, log_ns, _ in reader.messages():
            times[connection.topic].append(log_ns)
            bar.update(1)
        bar.close()
        start_ns = reader.start_time if reader.message_count else 0
        duration_s = reader.duration / NS_PER_S if reader.message_count else 0.0
        message_count = reader.message_count
    topics = [
        _summary(name, types[name], np.asarray(values, dtype=np.int64), start_ns, reliability[name])
        for name, values in sorted(times.items())
    ]
    return {
        "bag": str(folder),
        "storage": meta.get("storage_identifier"),
        "version": meta.get("version"),
        "files": [{"path": p.name, "bytes": p.stat().st_size} for p in parts],
        "start_ns": start_ns,
        "duration_s": duration_s,
        "message_count": message_count,
        "custom_data": dict(meta.get("custom_data") or {}),
        "topics": [t.__dict__ for t in topics],
    }


def format_info(info: dict[str, Any]) -> str:
    """``bag_info`` as text."""
    size = sum(f["bytes"] for f in info["files"])
    lines = [
        f"bag:       {info['bag']} (rosbag2 v{info['version']}, {info['storage']})",
        f"files:     {', '.join(f['path'] for f in info['files'])} ({size / 1e6:.2f} MB)",
        f"duration:  {info['duration_s']:.3f} s, {info['message_count']} messages",
    ]
    custom = info.get("custom_data") or {}
    if custom.get("rig_id"):
        lines += [
            f"rig:       {custom.get('rig_id')} (namespace {custom.get('namespace', '?')}), "
            f"started {custom.get('start_wall', '?')}",
            f"software:  eh_bag {custom.get('software_version', '?')}, "
            f"plant {custom.get('plant_file') or 'default'}, "
            f"design {custom.get('design_file') or 'preset'}, config hash {custom.get('config_hash', '?')}",
        ]
    lines += [
        f"{'topic':<26} {'type':<38} {'count':>8} {'rate Hz':>9} {'gaps':>5} {'longest gap':>12}  qos",
    ]
    for t in info["topics"]:
        gap = f"{t['longest_gap_s'] * 1e3:.1f} ms @{t['longest_gap_at_s']:.2f}s" if t["count"] > 2 else "-"
        lines.append(
            f"{t['name']:<26} {t['type_name']:<38} {t['count']:>8} {t['rate_hz']:>9.1f} {t['gaps']:>5} "
            f"{gap:>12}  {t['reliability']}"
        )
    return "\n".join(lines)
