"""The garbage collector: its modes (a node's ``gc_mode`` parameter) and the heap freeze after start-up."""

from __future__ import annotations

import gc

GC_MODES = ("default", "freeze", "disable")
"""``default``; ``freeze``: gc.freeze() after start-up, the collector never rescans the long-lived objects;
``disable``: no collections at all."""


def freeze_heap() -> None:
    """Collect once, then move every object alive now out of the collector's reach (``gc.freeze``).

    Call when the nodes are built, before the loop starts: a full (generation 2)
    collection walks every tracked object, and the imports (rclpy, numpy, numba,
    llvmlite) leave hundreds of thousands. Measured in the container's cycle:
    generation-2 collections of 173, 103 and 83 ms in 30 s, each a late burst
    of that many periods (the cycle thread under SCHED_FIFO waited for nothing
    else). Collections of what the loop allocates later stay short.
    """
    gc.collect()
    gc.freeze()


def apply_gc_mode(gc_mode: str) -> str:
    """Apply one of :data:`GC_MODES` (``freeze``: :func:`freeze_heap`); a note for the log ("" for the
    default); ValueError naming the modes for any other."""
    if gc_mode == "freeze":
        freeze_heap()
        return "gc frozen"
    if gc_mode == "disable":
        gc.collect()
        gc.disable()
        return "gc disabled"
    if gc_mode != "default":
        raise ValueError(f"gc_mode: {gc_mode!r} is not one of {', '.join(GC_MODES)}")
    return ""


__all__ = ["GC_MODES", "apply_gc_mode", "freeze_heap"]
