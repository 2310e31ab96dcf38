"""The controller's e-stop latch, as a pure state machine (no rclpy).

The operator's panel publishes ``estop`` (std_msgs/Bool, true = engaged;
docs/contract.md). The node hands every message to :meth:`EStopLatch.input`
and asks :attr:`EStopLatch.latched` in every control step: while latched,
the step publishes the safe command (u = 0, spool centred) and does not
step the law, whatever the data and the watchdog say.

States (:class:`EStopState`, as /diagnostics reports them):

- ``clear``: no e-stop; the law runs (subject to the watchdog).
- ``engaged``: the panel says true; latched.
- ``latched``: the panel went back to false (or its publisher died: no
  message changes nothing), the latch holds until :meth:`EStopLatch.reset`,
  the deliberate reset (the node's ``~/reset_estop`` service).

A reset is refused while the panel still says true. A reset from
``latched`` clears the latch; the node resets the law before its next
step (the piston stood while the reference went on: the integrators held
during the stop are wrong for the new start). Lifecycle transitions do not
touch the latch: the node keeps one latch for its whole life.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class EStopState(enum.StrEnum):
    """The e-stop latch's state (a ``str``: ``EStopState.CLEAR == "clear"``)."""

    CLEAR = "clear"
    ENGAGED = "engaged"
    LATCHED = "latched"


@dataclass(frozen=True, slots=True)
class EStopTransition:
    """One change of the latch: the new state and a sentence for the log and /diagnostics."""

    state: EStopState
    note: str


class EStopLatch:
    """The latch of the module docstring; one per controller node, for the node's whole life."""

    def __init__(self) -> None:
        self._state = EStopState.CLEAR
        self._engagements = 0
        self._resets = 0
        self._refused = 0
        self._since = -1.0
        self._reset_pending = False

    @property
    def state(self) -> EStopState:
        """``clear``, ``engaged`` or ``latched``."""
        return self._state

    @property
    def latched(self) -> bool:
        """True while the safe command must go out (``engaged`` or ``latched``)."""
        return self._state is not EStopState.CLEAR

    @property
    def engagements(self) -> int:
        """Transitions into ``engaged`` from ``clear`` or ``latched`` so far."""
        return self._engagements

    @property
    def resets(self) -> int:
        """Accepted resets so far."""
        return self._resets

    @property
    def refused(self) -> int:
        """Refused reset requests so far (the panel still engaged)."""
        return self._refused

    @property
    def since(self) -> float:
        """When the latch last engaged [s] in the caller's clock (-1: never)."""
        return self._since

    def input(self, engaged: bool, now: float) -> EStopTransition | None:
        """A message of the panel at ``now`` [s]: the transition it makes, or None (no change)."""
        if engaged:
            if self._state is EStopState.ENGAGED:
                return None
            self._state = EStopState.ENGAGED
            self._engagements += 1
            self._since = now
            return EStopTransition(self._state, "e-stop engaged: valve centred, latched until reset")
        if self._state is EStopState.ENGAGED:
            self._state = EStopState.LATCHED
            return EStopTransition(
                self._state, "e-stop released on the panel: still latched, waiting for ~/reset_estop"
            )
        return None

    def reset(self) -> tuple[bool, str]:
        """The deliberate reset: (accepted, the reason). Refused while the panel says engaged."""
        if self._state is EStopState.ENGAGED:
            self._refused += 1
            return False, "refused: the e-stop is still engaged (release it on the panel first)"
        if self._state is EStopState.CLEAR:
            return True, "no e-stop latched: nothing to reset"
        self._state = EStopState.CLEAR
        self._resets += 1
        self._reset_pending = True
        return True, "e-stop reset: the law is reset and re-engaged"

    def take_reset(self) -> bool:
        """True once after an accepted reset: the node resets the law before its next step."""
        pending, self._reset_pending = self._reset_pending, False
        return pending
