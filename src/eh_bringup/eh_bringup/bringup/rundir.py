"""The run folder: what a run writes into it besides the node logs and ``params.yaml``."""

from __future__ import annotations

import shutil
from datetime import datetime
from pathlib import Path

from eh_bringup.bringup.options import PROG

CONTROLLER_LOG, METRICS_FILE, REPORT_DIR = "controller.csv", "metrics.json", "report"
"""In the run folder: the controller's per-tick log, the metrics from it (no bag report), the report."""
RUN_OUTPUTS = (CONTROLLER_LOG, METRICS_FILE, REPORT_DIR)
"""What a run writes into its run folder besides the node logs and params.yaml (which it rewrites)."""


def timestamp() -> str:
    """Now as ``YYYYmmdd-HHMMSS``: the default name of a run's folder and bag."""
    return datetime.now().strftime("%Y%m%d-%H%M%S")


def clear_outputs(run_dir: Path) -> None:
    """Remove an earlier run's outputs from a reused run folder: a run whose controller never started
    must not be reported from the previous run's controller.csv."""
    stale = [run_dir / name for name in RUN_OUTPUTS if (run_dir / name).exists()]
    for path in stale:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()
    if stale:
        names = ", ".join(path.name for path in stale)
        print(f"[{PROG}] run folder {run_dir} reused: the earlier run's {names} removed")
