"""The figure of ``eh-bag identify --plot``: the fits' residuals and the spool against both valve models."""

from __future__ import annotations

from pathlib import Path

from eh_bag.identify.types import Identification


def plot_identification(result: Identification, path: Path) -> None:
    """Residuals of the two equation-error fits and the spool against both valve models."""
    # matplotlib only here: only --plot needs it, and importing it took 8.8 s on this host (font cache).
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    c = result.curves
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    axes[0].plot(c["t_mechanics"], c["mechanics_residual_N"], ".", ms=1)
    axes[0].set_ylabel("eq. (2) residual [N]")
    axes[1].plot(c["t"], c["pressure_residual_Pa_per_s"], ".", ms=1)
    axes[1].set_ylabel("eq. (5) residual [Pa/s]")
    axes[2].plot(c["t_valve"], c["x4"] * 1e3, lw=0.8, label="measured")
    axes[2].plot(c["t_valve"], c["x4_first_order"] * 1e3, lw=0.6, label="eq. (7), first order")
    axes[2].plot(c["t_valve"], c["x4_second_order"] * 1e3, lw=0.6, ls="--", label="eq. (6), second order")
    axes[2].set_ylabel("spool x4 [mm]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper right")
    fig.suptitle("eh-bag identify: fit residuals and spool simulation")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
