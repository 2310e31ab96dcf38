"""Reference generator: integration error, cost per 1 ms sample, attractor statistics (issue 2)."""

from __future__ import annotations

from eh_reference.core.measure import main as measure_main


def main() -> None:
    """Print the figures of :mod:`eh_reference.core.measure` for the default configuration."""
    measure_main()
