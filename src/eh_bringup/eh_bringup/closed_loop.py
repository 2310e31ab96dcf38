"""The offline closed loop, now :mod:`eh_controller.core.closed_loop` (re-exported for existing callers).

eh_bag's replay needs the loop too, and eh_bringup depends on eh_bag: with
the loop in eh_bringup the two packages imported each other.
"""

from __future__ import annotations

from eh_controller.core.closed_loop import (
    CSV_COLUMNS,
    OpenLoopInput,
    Plant,
    Reference,
    SensorReader,
    Trace,
    run,
)

__all__ = ["CSV_COLUMNS", "OpenLoopInput", "Plant", "Reference", "SensorReader", "Trace", "run"]
