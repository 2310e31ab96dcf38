"""How a run is refused or cut short: the errors of the bring-up.

- :class:`ParameterError` (of :mod:`eh_msgs_py.params`): a run that cannot start as asked (an option, a
  params file, a parameter or a value no node takes); one line on stderr, exit status 2, nothing started;
- :class:`Interrupted`: a stop signal, raised where the run is, so that its stop path runs; exit status
  128 + the signal's number.
"""

from __future__ import annotations

import signal

from eh_msgs_py.params import ParameterError


class Interrupted(KeyboardInterrupt):
    """A stop signal, raised where the run is (the stop path of run_stack then runs)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


__all__ = ["Interrupted", "ParameterError"]
