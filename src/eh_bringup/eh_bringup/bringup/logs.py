"""A node's log after it exited early: its last lines, and the one line that says why."""

from __future__ import annotations

from eh_bringup.bringup.layout import CONTAINER, CONTROLLER, RECORDER, REFERENCE, SIMULATOR

LOG_TAIL_LINES = 3
"""How many of its last log lines eh-bringup shows for a node that exited early."""


def exit_reason(text: str, name: str) -> str:
    """Why a process exited, from its log: its last ``program: reason`` line (the one line each console
    script prints for a refused start: start_node, the container), else its last line."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    programs = {name, CONTAINER, *(n.executable for n in (REFERENCE, CONTROLLER, SIMULATOR, RECORDER))}
    own = [line for line in lines if line.split(": ", 1)[0] in programs]
    return (own or lines or ["no output (see its log)"])[-1]


def log_tail(text: str, lines: int = LOG_TAIL_LINES) -> list[str]:
    """The last ``lines`` non-empty lines of a node's log (its error, when it failed at start)."""
    return [line.rstrip() for line in text.splitlines() if line.strip()][-lines:]
