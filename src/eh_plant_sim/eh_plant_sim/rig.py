"""The simulated rig's per-period work, without rclpy: what :class:`eh_plant_sim.node.PlantSimNode` does
each control period between its ROS inputs and outputs.

:class:`SimulatedRig` holds the plant (:class:`eh_plant_sim.core.SimulationPlant`), its sensor model and
the injected sensor fault, the period schedule (integer nanoseconds on the schedule's clock: sim time in
lockstep, steady time in real time) and the command the valve holds, with the real-time commands not
applied yet (by steady arrival time) and the counters the node reports on /diagnostics. The node keeps
everything ROS: topics, stamps (ROS time), timers, the start gate, the lifecycle.
"""

from __future__ import annotations

import time
from collections import deque

from eh_plant_sim.core import EndStops, SimulationConfig, SimulationPlant
from eh_plant_sim.faults import PistonSensorFault
from eh_plant_sim.sensors import Sensors

COMMAND_DELAY_BINS = 4
"""Whole periods between a command's sample and the period it acts in: 0, 1, 2, 3 or more (the
diagnostics' command_delay_<n>_total keys, eh_msgs_py.diagnostics.COMMAND_DELAY_KEYS)."""

Reading = tuple[float, float | None, float, float, float | None]
"""One sensor reading: piston position, piston velocity (None: not published), load pressure, spool
position, spool velocity (None: not published)."""


class SimulatedRig:
    """The plant, its sensors and the held command, one control period at a time (module docstring)."""

    def __init__(
        self,
        config: SimulationConfig,
        end_stops: EndStops,
        sensors: Sensors,
        fault: PistonSensorFault,
        *,
        next_period: bool = False,
        publish_piston_velocity: bool = True,
        publish_spool_velocity: bool = True,
        delay_bins: int = COMMAND_DELAY_BINS,
    ) -> None:
        self.plant = SimulationPlant(config, end_stops)
        # One throwaway step compiles the numba kernel now, not in the first period of the run.
        self.plant.step(0.0)
        self.plant.reset()
        self.sensors = sensors
        self.fault = fault
        self.period_ns = round(config.control_period * 1e9)
        self.next_period = next_period
        """Real time: commands act from the first period boundary after their arrival (a read-update-write
        driver); otherwise from the sub-step after their arrival."""
        self.publish_piston_velocity = publish_piston_velocity
        self.publish_spool_velocity = publish_spool_velocity
        self.steps = 0
        self.start_ns = 0
        """The schedule's start [ns] (0 in lockstep)."""
        self.u = 0.0
        """The command the valve holds."""
        self.u_stamp_ns = -1
        """Real time: the schedule time of the sample the held command answers (-1: none)."""
        self.last_command_wall = -1.0
        """Steady time of the newest command [s]."""
        self.arrivals: deque[tuple[int, float, int]] = deque()
        """Real time: commands not applied yet, as (steady arrival [ns], u, schedule time answered [ns])."""
        self.superseded = 0
        self.command_delays = [0] * delay_bins
        self.late_periods = 0
        self.centred = 0

    def now_ns(self) -> int:
        """The current period boundary on the schedule's clock (sim time, or steady in real time)."""
        return self.start_ns + self.steps * self.period_ns

    def centre(self) -> None:
        """The valve centred (u = 0); commands not applied yet are dropped."""
        self.u, self.u_stamp_ns = 0.0, -1
        self.arrivals.clear()

    def step(self, u: float, u_new: float | None = None, switch_substeps: int = 0) -> str | None:
        """One period: ``u`` held, or ``u`` until sub-step ``switch_substeps`` and ``u_new`` after it; the
        plant's refusal (its message) when the inputs left the floating-point range, else None."""
        refused: str | None = None
        try:
            self.plant.step_switching(u, u if u_new is None else u_new, switch_substeps)
        except ValueError as err:
            # The plant core refuses inputs that leave the floating-point range; hold the valve centred
            # instead of dying, so the recorder and the controller see what happened.
            refused = str(err)
            self.plant.step(0.0)
        self.steps += 1
        return refused

    def reading(self) -> Reading:
        """The sensors' reading of the current state (one per step: a re-sent sample repeats it, the same
        as eh-sim's loop), the piston fault applied."""
        x1, x2, x3, x4, x5 = self.plant.state.tolist()
        m1, m2, m3, m4 = self.sensors.read(self.steps, x1, x2, x3, x4)
        if self.fault.config.kind != "none":
            m1 = self.fault.apply(self.steps * self.period_ns * 1e-9, m1)
        piston_velocity = m2 if self.publish_piston_velocity else None
        spool_velocity = x5 if self.publish_spool_velocity else None
        return m1, piston_velocity, m3, m4, spool_velocity

    def count_command_delay(self) -> None:
        """Count, for the period about to be integrated, the whole periods between the sample the applied
        command answers and the period's start (command_delay_<n>_total; none while no command)."""
        if self.u_stamp_ns >= 0:
            age = (self.now_ns() - self.u_stamp_ns) // self.period_ns
            self.command_delays[max(0, min(age, len(self.command_delays) - 1))] += 1

    def take_commands(self) -> tuple[float, int]:
        """The commands that act in the period about to be integrated: (u held at its start, sub-step
        from which ``self.u`` acts). ``arrival``: the newest command that arrived in the period acts
        from the sub-step after its arrival (a rig's valve does not see it earlier; an older one of the
        same period is superseded, counted); ``next_period``: commands act from the first boundary
        after their arrival, one period late at best, as a read-update-write driver applies them."""
        start = self.now_ns()
        end = start + self.period_ns
        cutoff = start if self.next_period else end
        held, switch, seen = self.u, 0, 0
        substep = max(self.period_ns // self.plant.substeps, 1)
        while self.arrivals and self.arrivals[0][0] < cutoff:
            arrival, u, stamp = self.arrivals.popleft()
            if arrival < start:
                held = u  # arrived in a period already integrated (or before this one: next_period)
                switch = 0
            else:
                seen += 1
                switch = -(-(arrival - start) // substep)
            self.u, self.u_stamp_ns = u, stamp
        self.superseded += max(seen - 1, 0)
        if switch == 0:
            held = self.u
        return held, switch

    def latch_commands(self, boundary_ns: int) -> None:
        """The commands taken at the boundary ``boundary_ns`` (steady) arrived before it: a driver's write
        at t_k sends every command it has by then."""
        self.arrivals = deque((min(a, boundary_ns - 1), u, s) for a, u, s in self.arrivals)

    def timed_out(self, timeout_s: float) -> bool:
        """No command came for ``timeout_s`` (steady time)."""
        return time.monotonic() - self.last_command_wall > timeout_s

    def write(self, u: float | None, switch_substeps: int, late: bool, timeout_s: float | None) -> str | None:
        """The container's write: advance one period with ``u`` acting from sub-step ``switch_substeps``
        (None: the held command; with ``timeout_s`` (real time) the valve centres once none came for that
        long); ``late``: a period the loop missed (counted). The plant's refusal, as :meth:`step`."""
        held = self.u
        if u is not None:
            self.last_command_wall = time.monotonic()
            self.u_stamp_ns = self.now_ns()
            self.u = u
        elif timeout_s is not None and self.timed_out(timeout_s):
            self.centred += held != 0.0
            self.u, self.u_stamp_ns = 0.0, -1
        if late:
            self.late_periods += 1
        self.count_command_delay()
        return self.step(held, self.u, switch_substeps if u is not None else 0)
