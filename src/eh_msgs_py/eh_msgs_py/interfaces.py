"""The typed interfaces of the composed cycle, split as ros2_control splits a loop.

ros2_control's ``ros2_control_node`` runs one loop that calls, each period and in this order, the
hardware's ``read()``, every controller's ``update()`` and the hardware's ``write()``
(controller_manager/src/ros2_control_node.cpp). The container of this stack (``eh_bringup.container``)
does the same with three nodes in one process, and calls them only through these protocols:

- :class:`Hardware` (the plant simulator, or anything standing in for a rig): ``read()`` takes the
  sample at the current period boundary and publishes it, ``write(u, ...)`` applies a command and
  advances one period.
- :class:`ReferenceSource` (the Chen reference node): ``sample(t, piston)``, the reference at a time.
- :class:`CycleController` (the sliding-mode controller node): ``update(...)`` takes the period's
  reference and sensor messages and returns the command it published (None: none this period).
- :class:`HostedNode`: what the container asks of every node it hosts at the start and the end of a
  run (a failure flag, a configure error, the last diagnostics report, the end-of-run work).

The protocols are structural (``typing.Protocol``): the node classes need not inherit from them;
mypy checks that each node the container builds satisfies the one it is used as. Pure Python: the
message types are named only for type checking.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from rclpy.clock import Clock
    from sensor_msgs.msg import FluidPressure, JointState

    from eh_msgs_py.samples import Command

Sample = tuple["JointState", "FluidPressure", "JointState"]
"""One sample of the rig as its messages: piston (JointState), load pressure, spool (JointState)."""


class HostedNode(Protocol):
    """What the container needs of any node it hosts, beyond rclpy's ``Node``."""

    @property
    def failed(self) -> bool:
        """The node hit an error it cannot run on (the run ends, exit 1)."""
        ...

    @property
    def configure_error(self) -> str:
        """Why ``on_configure`` failed, one line ("" when it did not, or when the node has none)."""
        ...

    def final_report(self, wait_for_listener_s: float) -> None:
        """Publish one last /diagnostics report with the run's totals and wait (bounded) for it to be
        acknowledged; first wait up to ``wait_for_listener_s`` for a listener to have matched."""
        ...

    def finish(self) -> None:
        """The end-of-run work the node's own console script does after destroying it (the
        controller writes its log); nothing for most nodes."""
        ...

    def take_clock(self) -> Clock | None:
        """Lockstep in the container: stop following /clock and return the clock that the cycle sets
        to each sample's stamp instead (None: the node does not follow sim time, or keeps its
        subscription)."""
        ...


class Hardware(HostedNode, Protocol):
    """The hardware side of the cycle: read a sample, write a command (ros2_control's
    ``read()`` / ``write()``)."""

    @property
    def mode(self) -> str:
        """``"lockstep"`` (sim time, as fast as the loop goes) or ``"realtime"`` (steady clock)."""
        ...

    @property
    def period_ns(self) -> int:
        """The control period [ns]."""
        ...

    @property
    def substeps(self) -> int:
        """Integration sub-steps per period: the resolution of a command's landing time."""
        ...

    @property
    def started(self) -> bool:
        """The first sample may go out (lockstep: its subscribers matched; real time: always)."""
        ...

    @property
    def done(self) -> bool:
        """The run's duration is over (or the hardware failed)."""
        ...

    def now_ns(self) -> int:
        """The current period boundary [ns] on the schedule's clock (a deadline in real time)."""
        ...

    def stamp_ns(self) -> int:
        """The current sample's stamp [ns] (ROS time)."""
        ...

    def restart_schedule(self) -> None:
        """Real time: start the period schedule from now (the start-up is not late periods)."""
        ...

    def read(self) -> Sample:
        """Take and publish the sample at the current period boundary; its messages (reused by the
        next call)."""
        ...

    def write(self, u: float | None, switch_substeps: int = 0, late: bool = False) -> None:
        """Advance one period with ``u`` acting from sub-step ``switch_substeps`` (the held command
        before it); ``u`` None: no command this period; ``late``: a period the loop missed."""
        ...


class ReferenceSource(HostedNode, Protocol):
    """The reference, sampled by the cycle at each period's time."""

    @property
    def started(self) -> bool:
        """The first reference may go out."""
        ...

    def sample(self, t: float, piston: JointState) -> JointState | None:
        """The reference at ``t`` [s] given the period's piston sample, published on its topic as its
        rate asks; None before a valid piston sample."""
        ...


class CycleController(HostedNode, Protocol):
    """A controller stepped by the cycle (ros2_control's ``update()``)."""

    def update(
        self,
        reference: JointState | None,
        piston: JointState,
        pressure: FluidPressure | None,
        spool: JointState,
    ) -> Command | None:
        """Take the period's reference and sensor messages (the same parsers and checks as from DDS),
        step, publish; the command published in this call (None: no step this period)."""
        ...
