"""The layout's arrangement drawn with matplotlib from a bag: ``python -m eh_live.figure BAG OUT.png``.

Not a Foxglove screenshot (no Foxglove app runs here): the same six panels in the same places as
``config/eh_live_layout.json`` (:mod:`eh_live.layout`), drawn from the views a bag holds (or derives,
:func:`eh_live.playback.load_bag`): each plot's min/max envelope as a band and its last value as a line,
the states as a state-transitions strip, and the last /diagnostics status of each node as the
Diagnostics panel lists them. The README's picture is made so.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from rclpy.serialization import deserialize_message

from eh_live.layout import DIAGNOSTICS_TITLE, PLOTS, STATES_TITLE
from eh_live.playback import _namespace, load_bag
from eh_msgs_py import cdr, topics, views

LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
COLOURS = {
    "init": "#f0c040",
    "running": "#50a050",
    "fault": "#d04040",
    "active": "#50a050",
    "inactive": "#a0a0a0",
    "": "#d8d8d8",
}


def _series(bag: Any, namespace: str) -> dict[str, tuple[list[float], list[tuple[float, ...]]]]:
    """Per envelope view: (times [s from the start], positions)."""
    out: dict[str, tuple[list[float], list[tuple[float, ...]]]] = {}
    start = bag.time_range[0]
    for m in bag.messages:
        for topic in views.ENVELOPE_TOPICS:
            if m.topic == topic.resolve(namespace):
                js = cdr.decode_joint_state(m.data)
                times, values = out.setdefault(topic.name, ([], []))
                times.append((m.log_time - start) * 1e-9)
                values.append(js.position)
    return out


def draw(bag_path: Path, out: Path, title: str = "") -> None:
    """Draw ``bag_path``'s run in the layout's arrangement into ``out``."""
    from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415

    bag = load_bag(bag_path)
    namespace = _namespace(set(bag.types))
    series = _series(bag, namespace)
    start = bag.time_range[0]
    fig, axes = plt.subplots(3, 2, figsize=(13, 9), constrained_layout=True)
    for ax, (panel, lines) in zip(axes.flat[:4], PLOTS.items(), strict=True):
        right = None
        for s in lines:
            if s.stat != "last" or s.topic.name not in series:
                continue
            times, values = series[s.topic.name]
            target = ax
            if s.right_axis:
                right = right or ax.twinx()
                target = right
            i = views.entry_index(s.topic, s.signal, "last")
            lo, hi = views.entry_index(s.topic, s.signal, "min"), views.entry_index(s.topic, s.signal, "max")
            colour = "C3" if s.right_axis else None
            (line,) = target.plot(times, [v[i] for v in values], lw=0.9, label=s.label, color=colour)
            has_band = any(x.signal == s.signal and x.stat == "min" for x in lines)
            if has_band:
                target.fill_between(
                    times,
                    [v[lo] for v in values],
                    [v[hi] for v in values],
                    color=line.get_color(),
                    alpha=0.3,
                    lw=0,
                    label=f"{s.signal} min..max",
                )
        handles, labels = ax.get_legend_handles_labels()
        if right is not None:
            h2, l2 = right.get_legend_handles_labels()
            handles, labels = handles + h2, labels + l2
        ax.legend(handles, labels, fontsize=7, loc="upper right")
        ax.set_title(panel, fontsize=10)
        ax.set_xlabel("time [s]", fontsize=8)
        ax.grid(alpha=0.3)
    states_ax, diag_ax = axes.flat[4], axes.flat[5]
    state_topic = views.STATE.resolve(namespace)
    transitions: dict[str, list[tuple[float, str]]] = {key: [] for key in views.STATE_KEYS}
    last_status: dict[str, tuple[int, str]] = {}
    for m in bag.messages:
        if m.topic == state_topic:
            array = deserialize_message(m.data, DiagnosticArray)
            t = (m.log_time - start) * 1e-9
            for kv in array.status[0].values:
                if kv.key in transitions and (
                    not transitions[kv.key] or transitions[kv.key][-1][1] != kv.value
                ):
                    transitions[kv.key].append((t, kv.value))
        elif m.topic == topics.DIAGNOSTICS.name:
            array = deserialize_message(m.data, DiagnosticArray)
            for status in array.status:
                last_status[status.name] = (
                    status.level[0] if isinstance(status.level, bytes) else status.level,
                    status.message,
                )
    end = (bag.time_range[1] - start) * 1e-9
    for row, key in enumerate(views.STATE_KEYS):
        changes = transitions[key]
        for j, (t, value) in enumerate(changes):
            t_end = changes[j + 1][0] if j + 1 < len(changes) else end
            states_ax.broken_barh([(t, t_end - t)], (row - 0.4, 0.8), color=COLOURS.get(value, "#7090c0"))
            states_ax.text(t, row, f" {value or '(none)'}", va="center", fontsize=7)
    states_ax.set_yticks(range(len(views.STATE_KEYS)), list(views.STATE_KEYS))
    states_ax.set_xlim(0, end)
    states_ax.invert_yaxis()  # the first state on top, as the panel lists its series
    states_ax.set_title(f"{STATES_TITLE} ({state_topic})", fontsize=10)
    states_ax.set_xlabel("time [s]", fontsize=8)
    diag_ax.axis("off")
    diag_ax.set_title(f"{DIAGNOSTICS_TITLE} (last status of each node)", fontsize=10)
    rows = [
        f"[{LEVELS.get(lvl, str(lvl))}] {name}: {text}" for name, (lvl, text) in sorted(last_status.items())
    ]
    diag_ax.text(0.0, 1.0, "\n".join(rows) or "(no /diagnostics)", va="top", family="monospace", fontsize=7)
    fig.suptitle(
        f"eh-live's layout, its panels drawn with matplotlib from {title or 'the bag ' + str(bag_path)} "
        "(not a Foxglove screenshot)",
        fontsize=10,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m eh_live.figure", description=__doc__.split("\n")[0] if __doc__ else ""
    )
    parser.add_argument("bag", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--title", default="", help="what the run is (default: the bag's path)")
    args = parser.parse_args(argv)
    draw(args.bag, args.out, args.title)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
