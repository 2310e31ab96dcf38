"""``eh-bringup``: the whole loop as separate processes, for a duration, in one mode; then its metrics.

    eh-bringup demo                       # lockstep, 10 s of sim time, recorded, metrics printed
    eh-bringup run --mode realtime --duration 5 --no-record
    eh-bringup run --mode lockstep --controller pid --reference sine --duration 3
    eh-bringup nodes --no-sim             # the nodes a run starts (same set as the launch file)

Each node (reference, controller, simulator, recorder) runs as its own
process in its own process group, in a ROS domain leased for the run (or
the ``ROS_DOMAIN_ID`` of the environment), loopback only unless the
environment says otherwise (:mod:`eh_msgs_py.runtime.environment`). Parameters: the
preset ``eh_bringup/config/<mode>.yaml`` (the file the launch file loads)
with this run's overrides, written to ``<run dir>/params.yaml``.

- lockstep: the simulator stops itself at ``--duration`` sim seconds; the
  bringup then stops the others. When recording, the simulator and the
  reference wait for the recorder's subscriptions too before the first step
  (``min_subscribers``), so the bag starts at t = 0.
- realtime: the bringup stops everything after ``--duration`` wall seconds.

Stopping is SIGINT, a bounded wait, SIGKILL (:mod:`eh_bringup.processes`),
the loop nodes first and the recorder only after they exited, so it receives
their last messages; nothing outlives the command, also on Ctrl-C or an error. While running,
the bringup listens to /diagnostics and prints progress. At the end it
prints the tracking metrics: from ``eh-bag report`` of the bag when
recording, else from the controller's per-tick log (``controller.csv``),
computed with :func:`eh_bag.metrics.tracking_metrics` (the definition of
``eh-sim``).

The package, one job a module: :mod:`.layout` (the nodes and the processes of a run), :mod:`.options`
(a run's options and result), :mod:`.params` (its node parameters), :mod:`.checks` (everything checked
before a start), :mod:`.run` (:func:`run_stack`), :mod:`.monitor` (/diagnostics while it runs),
:mod:`.cpu`, :mod:`.logs`, :mod:`.rundir`, :mod:`.metrics`, :mod:`.summary` (the end of a run),
:mod:`.signals` (stop signals), :mod:`.errors`, :mod:`.cli` (the command line).
"""

from __future__ import annotations

from eh_bringup.bringup.checks import check_params
from eh_bringup.bringup.cli import main
from eh_bringup.bringup.errors import Interrupted, ParameterError
from eh_bringup.bringup.layout import (
    CONTAINER,
    CONTROLLER,
    LAYOUTS,
    RECORDER,
    REFERENCE,
    SIMULATOR,
    NodeLaunch,
    ProcessLaunch,
    node_set,
    process_set,
)
from eh_bringup.bringup.metrics import METRICS_START, log_metrics
from eh_bringup.bringup.options import MODES, PROG, RunOptions, RunResult
from eh_bringup.bringup.params import DRIVER_PARAMS, build_params, load_params_file, preset_file
from eh_bringup.bringup.run import run_stack
from eh_bringup.bringup.rundir import CONTROLLER_LOG
from eh_bringup.bringup.summary import summarise

__all__ = [
    "CONTAINER",
    "CONTROLLER",
    "CONTROLLER_LOG",
    "DRIVER_PARAMS",
    "LAYOUTS",
    "METRICS_START",
    "MODES",
    "PROG",
    "RECORDER",
    "REFERENCE",
    "SIMULATOR",
    "Interrupted",
    "NodeLaunch",
    "ParameterError",
    "ProcessLaunch",
    "RunOptions",
    "RunResult",
    "build_params",
    "check_params",
    "load_params_file",
    "log_metrics",
    "main",
    "node_set",
    "preset_file",
    "process_set",
    "run_stack",
    "summarise",
]
