"""PNG figures of offline runs (matplotlib's object API, no pyplot, no display needed).

- :func:`plot_trace`: one run: tracking (r and x1), tracking error, control
  action u, spool position x4 with the load pressure x3;
- :func:`plot_comparison`: several controllers on the same reference, laid
  out like the paper's Figs. 5-7 (tracking with each controller, the
  proposed law's control action) plus the tracking error of all of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from eh_bringup.closed_loop import Trace

_MM = 1e3
_MPA = 1e-6
_WIDTH = 10.0
_PANEL_HEIGHT = 2.3


def _figure(panels: int) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure  # noqa: PLC0415 - keep matplotlib out of --help and of tests that do not plot

    figure = Figure(figsize=(_WIDTH, _PANEL_HEIGHT * panels), layout="constrained")
    axes = figure.subplots(panels, 1, sharex=True, squeeze=False)[:, 0].tolist()
    return figure, axes


def _tracking(ax: Any, trace: Trace, label: str) -> None:
    ax.plot(trace.t, trace.r * _MM, color="black", lw=1.0, label="reference r")
    ax.plot(trace.t, trace.x1 * _MM, color="tab:blue", lw=0.9, ls="--", label=f"position x1 ({label})")
    ax.set_ylabel("position [mm]")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(True, alpha=0.3)


def plot_trace(trace: Trace, path: str | Path, title: str = "") -> None:
    """Write the four-panel figure of one run to ``path`` (PNG)."""
    figure, (track, error, control, spool) = _figure(4)
    if title:
        figure.suptitle(title)
    _tracking(track, trace, "plant")
    error.plot(trace.t, trace.error() * _MM, color="tab:red", lw=0.8)
    error.set_ylabel("error x1 - r [mm]")
    error.grid(True, alpha=0.3)
    control.plot(trace.t, trace.u, color="tab:green", lw=0.6)
    control.set_ylabel("control u [-]")
    control.grid(True, alpha=0.3)
    spool.plot(trace.t, trace.x4 * _MM, color="tab:purple", lw=0.7, label="spool x4")
    spool.set_ylabel("spool x4 [mm]")
    spool.grid(True, alpha=0.3)
    pressure = spool.twinx()
    pressure.plot(trace.t, trace.x3 * _MPA, color="tab:orange", lw=0.7, label="load pressure x3")
    pressure.set_ylabel("load pressure x3 [MPa]")
    lines = spool.get_lines() + pressure.get_lines()
    spool.legend(lines, [line.get_label() for line in lines], loc="upper right", fontsize="small")
    spool.set_xlabel("time [s]")
    figure.savefig(Path(path), dpi=110)


def plot_comparison(traces: Mapping[str, Trace], path: str | Path, title: str = "") -> None:
    """Write the paper-style comparison of ``traces`` (controller name -> trace) to ``path`` (PNG).

    One tracking panel per controller (Figs. 5 and 6), the tracking error of
    all controllers in one panel, and the control action of the first
    controller in ``traces`` (Fig. 7).
    """
    if not traces:
        raise ValueError("plot_comparison needs at least one trace")
    names = list(traces)
    figure, axes = _figure(len(names) + 2)
    if title:
        figure.suptitle(title)
    for ax, name in zip(axes, names, strict=False):
        _tracking(ax, traces[name], name)
        ax.set_title(f"output tracking with {name}", fontsize="medium")
    error = axes[len(names)]
    for order, name in enumerate(names):  # the first controller drawn on top
        error.plot(traces[name].t, traces[name].error() * _MM, lw=0.8, label=name, zorder=len(names) - order)
    error.set_ylabel("error x1 - r [mm]")
    error.legend(loc="upper right", fontsize="small")
    error.grid(True, alpha=0.3)
    control = axes[-1]
    control.plot(traces[names[0]].t, traces[names[0]].u, color="tab:green", lw=0.6)
    control.set_ylabel("control u [-]")
    control.set_title(f"control action of {names[0]}", fontsize="medium")
    control.grid(True, alpha=0.3)
    control.set_xlabel("time [s]")
    figure.savefig(Path(path), dpi=110)


__all__ = ["plot_comparison", "plot_trace"]
