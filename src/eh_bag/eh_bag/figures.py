"""PNG figures of a recorded run: tracking, error, control action, spool and pressure.

Units on the axes: positions in mm, pressure in MPa, time in s. A signal
missing from the bag (all NaN) is drawn as nothing and noted in the title.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from eh_bag.bagread import FloatArray

FIGURE_SIZE = (9.0, 4.0)


def _missing(*columns: FloatArray) -> bool:
    return all(not np.isfinite(c).any() for c in columns)


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(trace: dict[str, FloatArray], out: Path, title: str) -> list[Path]:
    """Write tracking.png, error.png, control.png and spool_pressure.png into ``out``; return their paths."""
    t = trace["t"]
    written: list[Path] = []

    fig, ax = plt.subplots(figsize=FIGURE_SIZE)
    ax.plot(t, trace["r"] * 1e3, label="reference r", lw=1.2)
    ax.plot(t, trace["x1"] * 1e3, label="piston x1", lw=1.0, ls="--")
    ax.set(xlabel="t [s]", ylabel="position [mm]", title=f"tracking: {title}")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "tracking.png"))

    fig, ax = plt.subplots(figsize=FIGURE_SIZE)
    ax.plot(t, (trace["x1"] - trace["r"]) * 1e3, lw=0.8)
    note = " (no data)" if _missing(trace["x1"] - trace["r"]) else ""
    ax.set(xlabel="t [s]", ylabel="e = x1 - r [mm]", title=f"tracking error{note}: {title}")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "error.png"))

    fig, ax = plt.subplots(figsize=FIGURE_SIZE)
    ax.plot(t, trace["u"], lw=0.8)
    note = " (no data)" if _missing(trace["u"]) else ""
    ax.set(xlabel="t [s]", ylabel="u [-]", title=f"control action{note}: {title}")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out / "control.png"))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(FIGURE_SIZE[0], 6.0), sharex=True)
    top.plot(t, trace["x4"] * 1e3, lw=0.8)
    top.set(ylabel="spool x4 [mm]", title=f"spool and load pressure: {title}")
    top.grid(alpha=0.3)
    bottom.plot(t, trace["x3"] * 1e-6, lw=0.8, color="tab:red")
    bottom.set(xlabel="t [s]", ylabel="load pressure x3 [MPa]")
    bottom.grid(alpha=0.3)
    written.append(_save(fig, out / "spool_pressure.png"))
    return written
