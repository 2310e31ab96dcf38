"""The Foxglove layout for the views (``config/eh_live_layout.json``), built from the views' definition.

:data:`PLOTS` says what each plot panel shows, as (view, signal, stat) triples; :func:`build_layout`
makes the layout with ``foxglove.layouts`` (the SDK's layout types: Layout JSON version 1, which the
Foxglove app imports from its Layouts menu), message paths such as ``/eh/view/tracking.position[2]``
(the index from :func:`eh_msgs_py.views.entry_index`). The README's picture draws the same panels in
the same arrangement from a bag (:mod:`eh_live.figure`).

Arrangement (three rows of two): reference and piston | tracking error; command and spool | load
pressure; states (State Transitions: lifecycle, watchdog, fault reason) | /diagnostics (summary).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import foxglove.layouts as fl

from eh_msgs_py import topics, views
from eh_msgs_py.config import config_file

LAYOUT_FILE = "eh_live_layout.json"
"""Name of the shipped layout in the package's config/ (share/eh_live/config when installed)."""


@dataclass(frozen=True)
class Series:
    """One line of a plot: ``stat`` (min, max, last) of ``signal`` of the envelope view ``topic``."""

    topic: topics.Topic
    signal: str
    stat: str
    label: str
    right_axis: bool = False

    def path(self, namespace: str) -> str:
        """The Foxglove message path of this series."""
        index = views.entry_index(self.topic, self.signal, self.stat)
        return f"{self.topic.resolve(namespace)}.position[{index}]"


def _envelope(topic: topics.Topic, signal: str, label: str, right: bool = False) -> list[Series]:
    return [
        Series(topic, signal, "min", f"{label} min", right),
        Series(topic, signal, "max", f"{label} max", right),
        Series(topic, signal, "last", label, right),
    ]


PLOTS: dict[str, list[Series]] = {
    "reference and piston [m]": [
        Series(views.TRACKING, "r", "last", "r"),
        *_envelope(views.TRACKING, "x1", "x1 piston"),
    ],
    "tracking error e = x1 - r [m]": _envelope(views.TRACKING, "e", "e"),
    "command u [-] and spool x4 [m]": [
        *_envelope(views.VALVE, "u", "u"),
        Series(views.VALVE, "x4", "last", "x4 spool", right_axis=True),
    ],
    "load pressure P_L [Pa]": _envelope(views.PRESSURE, "x3", "P_L"),
}
"""The four plot panels, in the layout's order (row by row)."""
STATES_TITLE = "states"
DIAGNOSTICS_TITLE = "/diagnostics"


def state_path(namespace: str, key: str) -> str:
    """Message path of a state of view/state (a key of :data:`eh_msgs_py.views.STATE_KEYS`)."""
    return f'{views.STATE.resolve(namespace)}.status[0].values[:]{{key=="{key}"}}.value'


def _plot(title: str, series: list[Series], namespace: str) -> fl.PlotPanel:
    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(
                    value=s.path(namespace),
                    label=s.label,
                    timestamp_method="headerStamp",
                    line_style="dotted" if s.stat != "last" else "solid",
                    use_right_y_axis=s.right_axis or None,
                )
                for s in series
            ],
            show_legend=True,
            is_synced=True,
        ),
    )


def build_layout(namespace: str = topics.DEFAULT_NAMESPACE) -> fl.Layout:
    """The layout for a loop in ``namespace``."""
    plots = [_plot(title, series, namespace) for title, series in PLOTS.items()]
    states = fl.StateTransitionsPanel(
        title=STATES_TITLE,
        config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(
                    value=state_path(namespace, key), label=key, timestamp_method="headerStamp"
                )
                for key in views.STATE_KEYS
            ],
            is_synced=True,
            show_legend=True,
        ),
    )
    diagnostics = fl.DiagnosticsSummaryPanel(
        title=DIAGNOSTICS_TITLE,
        config=fl.DiagnosticsSummaryConfig(topic_to_render=topics.DIAGNOSTICS.name, sort_by_level=True),
    )
    panels: list[fl.Content] = [*plots, states, diagnostics]
    rows = [
        fl.SplitItem(
            content=fl.SplitContainer(
                direction="row",
                items=[fl.SplitItem(content=panels[i]), fl.SplitItem(content=panels[i + 1])],
            )
        )
        for i in range(0, len(panels), 2)
    ]
    return fl.Layout(content=fl.SplitContainer(direction="column", items=rows))


def layout_json(namespace: str = topics.DEFAULT_NAMESPACE) -> str:
    """The layout as the JSON text shipped in config/ (indented, newline at the end)."""
    return json.dumps(json.loads(build_layout(namespace).to_json()), indent=2) + "\n"


def shipped_layout() -> Path:
    """The layout file of this installation (share/eh_live/config) or checkout (src/eh_live/config)."""
    return config_file("eh_live", LAYOUT_FILE)
