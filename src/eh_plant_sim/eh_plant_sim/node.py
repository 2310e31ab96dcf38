"""rclpy node of the actuator simulator: integrates the plant core, speaks the contract's topics.

Subscribes to ``servovalve_command``; publishes ``joint_states``,
``load_pressure``, ``spool`` (and ``/clock`` in lockstep mode) and
``/diagnostics``. The published values pass the sensor model of
:mod:`eh_plant_sim.sensors` (``sensors_preset`` ideal / rig / poor, each
``sensors.*`` parameter overriding it; one reading per step, as ``eh-sim
--sensors``); ``publish_piston_velocity: false`` leaves the piston velocity
empty, a rig without a velocity sensor; ``sensor_fault.*`` injects a frozen or
jumping piston position (:mod:`eh_plant_sim.faults`). Two time modes (parameter ``mode``):

- ``lockstep``: the simulator owns time. It publishes /clock t_k, then the
  sensors stamped t_k (so a follower's TimeSource, ``use_sim_time``, is at
  t_k before the samples), and advances one control period only when the command
  stamped t_k has arrived, so the loop is deterministic and runs as fast as
  the three processes allow. The first sample goes out only when every
  publisher (sensors, /clock) has ``min_subscribers.<topic>`` matched
  subscriptions (the bringup counts the recorder in), plus ``settle_s`` for
  discovery to complete on the subscriber side too, so no sample is lost to
  a listener that is still discovering; after ``startup_timeout_s`` the node
  gives up with an error (exit status 1). Until the first command arrives it
  re-sends the sample every ``resend_period_s``; duplicates are harmless
  (every node answers the stamp t_k, not the message).
  With ``duration_s`` > 0 the process exits when that sim time is reached.
- ``realtime``: a steady-clock timer advances the plant by the elapsed time
  in whole control periods and publishes the newest state, holding the
  latest valid command (the valve centres, u = 0, when no command arrived
  for ``command_timeout_s``), as a rig would.

- ``cycle`` (constructor argument, set by the container ``eh_bringup.container``
  when the controller runs in the same process): no command subscription and
  no timer of its own; the container's loop calls :meth:`PlantSimNode.read`
  (publish and return the sample at the period boundary) and
    :meth:`PlantSimNode.write` (the period's command, applied from the
  sub-step it arrived in; ``None``: held) once per period, in that order.

Before the node is destroyed (end of run or SIGINT) it waits up to
``flush_timeout_s`` for the reliable subscribers (the recorder) to
acknowledge the last samples.

Lifecycle (a managed node, ``~/change_state``): construction declares and
checks the parameters (:mod:`eh_plant_sim.parameters`); configure builds the
rig (the plant compiled, its sensors: :class:`eh_plant_sim.rig.SimulatedRig`,
the per-period work without rclpy), its topics and timers; cleanup releases
them; activate: samples flow and commands are applied (in real time the
schedule continues from the activation); deactivate: the valve centred
(u = 0), no samples, commands ignored. The console script configures and
activates at once unless ``autostart`` is false; the container before its
cycle.

Time is kept in integer nanoseconds so that stamps round-trip exactly.
Stamps are ROS time: sim time in lockstep (the /clock this node publishes
before the samples it stamps); in real time the node's clock (the system
clock), while the period schedule stays on the steady clock: a sample's
stamp is its steady-clock boundary plus an offset to the ROS time, taken
at the start and taken again when the two clocks drift more than
``_RESYNC_NS`` apart (a step of the system clock), so stamps lie within
0.1 s of ROS time and the schedule never jumps. A command's stamp (its
measurement's) is mapped back to the period it answers.
No mathematics here: the plant is :class:`eh_plant_sim.core.SimulationPlant`, stepped by the rig.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import rclpy
import rclpy.utilities
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock as RosClock
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String

from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.cdr import CdrError, decode_joint_state
from eh_msgs_py.hosted import DiagnosticsChannel, HostedNodeMixin
from eh_msgs_py.params import ParameterError, replace
from eh_msgs_py.qos import (
    CLOCK_QOS,
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    ROBOT_DESCRIPTION_QOS,
    command_subscription_qos,
)
from eh_msgs_py.robot_description import ROBOT_DESCRIPTION_TOPIC, parse_robot_description
from eh_msgs_py.runtime.clocks import steady_clock, steady_offset_ns
from eh_msgs_py.runtime.gate import SubscriberGate
from eh_msgs_py.runtime.heap import freeze_heap
from eh_msgs_py.runtime.scheduling import apply_process_tuning, set_cpu_affinity
from eh_msgs_py.runtime.signals import SHUTDOWN
from eh_msgs_py.runtime.spinning import make_executor, spin_until
from eh_msgs_py.runtime.startup import bring_up, start_node
from eh_msgs_py.validation import (
    RejectionCounter,
    check_declared,
    check_node_values,
    declare_dataclass,
    time_mode_of,
)
from eh_plant_sim.core import EndStops, SimulationConfig
from eh_plant_sim.faults import PistonSensorFault, SensorFaultConfig
from eh_plant_sim.parameters import (
    parameter_specs,
    sensor_model,
    simulation_config,
)
from eh_plant_sim.rig import SimulatedRig
from eh_plant_sim.sensors import Sensors

_RESYNC_NS = 100_000_000
"""Real time: take the stamps' offset to ROS time again beyond this drift [ns] (a system-clock step)."""


class PlantSimNode(LifecycleNode, HostedNodeMixin):
    """The simulated rig: see the module docstring for the two time modes and the lifecycle."""

    def __init__(self, *, cycle: bool = False) -> None:
        super().__init__("plant_sim_node")
        self._cycle = cycle
        self._active = False
        p = self._declare()
        self._names = list(p)
        self.mode: str = time_mode_of(self, p["mode"], owns_time=True)
        self.autostart: bool = p["autostart"]
        # The values checked now too (a bad one ends the start, exit 2); configure builds from them.
        simulation_config(p)
        # The cylinder's end caps (eh-bringup --urdf sets them from the URDF's joint limit).
        self._end_stops = declare_dataclass(self, "end_stops.", EndStops(), read_only=True)
        # The preset gives the defaults of the sensors.* parameters; each one set explicitly wins.
        self._sensor_model = declare_dataclass(
            self, "sensors.", sensor_model(p["sensors_preset"]), read_only=True
        )
        # Fault injection on the piston position (tests, benchmarks): none unless sensor_fault.kind is set.
        self._fault_config = declare_dataclass(self, "sensor_fault.", SensorFaultConfig(), read_only=True)
        self._limits = conv.SensorLimits()
        self._next_period = self.mode == "realtime" and p["command_timing"] == "next_period"  # read-only
        self._flush_timeout = 0.0
        self._rig: SimulatedRig | None = None
        self._entities: list[Any] = []
        self._contract_pubs: list[Any] = []
        self.done = False
        self.failed = False

    # --- lifecycle ----------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The parameters read, the rig built (the plant compiled, its sensors), its topics and timers
        opened."""
        p = {name: self.get_parameter(name).value for name in self._names}
        try:
            config = simulation_config(p)
        except ParameterError as err:
            self.get_logger().error(f"configure failed: {err}")
            self.configure_error = " ".join(str(err).split())
            return TransitionCallbackReturn.FAILURE
        self._build(p, config)
        # What configure built (the compiled plant kernel: numba's objects) out of the collector's reach,
        # as start_node did with the rest after construction (full collections were late periods).
        freeze_heap()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Samples flow and commands are applied; in real time the schedule continues from now."""
        if self.mode == "realtime" and self.rig.steps:
            self.restart_schedule()
        self._active = True
        self.get_logger().info("active: publishing")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The valve centred (u = 0), no more samples, commands ignored."""
        self._stop("inactive")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unconfigured again: the rig, its topics and timers released (the valve stays centred)."""
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: the valve centred, nothing published."""
        self._stop("finalized")
        return TransitionCallbackReturn.SUCCESS

    def _stop(self, label: str) -> None:
        was_active, self._active = self._active, False
        if self._rig is not None:
            self._rig.centre()  # commands not applied yet are dropped with the rest
        if was_active:
            self.get_logger().info(f"{label}: valve centred, publishing stopped")

    @property
    def rig(self) -> SimulatedRig:
        """The per-period work (configured only)."""
        assert self._rig is not None, "the simulator is not configured"
        return self._rig

    def _build(self, p: dict[str, Any], config: SimulationConfig) -> None:
        """What configure builds from the parameters' values ``p``: the rig, the topics, the timers, the
        start gate."""
        self._period_ns = round(config.control_period * 1e9)
        self._duration_ns = round(p["duration_s"] * 1e9)
        self._command_timeout = p["command_timeout_s"]
        self._flush_timeout = float(p["flush_timeout_s"])
        sensors = Sensors(self._sensor_model)
        self._pressure_variance = sensors.model.load_pressure_variance
        self._rig = SimulatedRig(
            config,
            self._end_stops,
            sensors,
            PistonSensorFault(self._fault_config),
            next_period=self._next_period,
            publish_piston_velocity=bool(p["publish_piston_velocity"]),
            publish_spool_velocity=bool(p["publish_spool_velocity"]),
            delay_bins=len(diag.COMMAND_DELAY_KEYS),
        )
        self._rejections = RejectionCounter()
        self._messages = (JointState(), FluidPressure(), JointState(), Clock())
        self._resends = 0
        self._stale_commands = 0
        # Real time: command timeouts (count, steady time of the last) and the window's longest tick gap.
        self._command_timeouts = 0
        self._last_centred_s = -1.0
        self._last_tick_ns = 0
        self._tick_gap_max_ns = 0
        self.commands_received = 0
        """Real time: valid commands taken so far (run_driver_cycle drains them at each boundary)."""
        self._wall_start = time.monotonic()
        # Real time: ROS time minus steady time [ns] for the stamps (0 in lockstep: sim time).
        self._offset_ns = 0
        self._resyncs = 0

        cycle = self._cycle
        entities = self._entities
        # Relative names: the namespace is the node's (``__ns``, launch ``namespace``).
        out_qos = CONTROL_QOS
        self._pub_piston = self.create_publisher(JointState, topics.JOINT_STATES.name, out_qos)
        self._pub_pressure = self.create_publisher(FluidPressure, topics.LOAD_PRESSURE.name, out_qos)
        self._pub_spool = self.create_publisher(JointState, topics.SPOOL.name, out_qos)
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
        entities += [self._pub_piston, self._pub_pressure, self._pub_spool, self._pub_diag]
        # The rig's URDF (latched), as the controller takes it: the end stops at its piston joint's limit.
        entities.append(
            self.create_subscription(
                String, ROBOT_DESCRIPTION_TOPIC, self._on_robot_description, ROBOT_DESCRIPTION_QOS
            )
        )
        if not cycle:
            # raw=True: the parser decodes the CDR bytes (eh_msgs_py.cdr), far cheaper than a message object.
            entities.append(
                self.create_subscription(
                    JointState,
                    topics.SERVOVALVE_COMMAND.name,
                    self._on_command,
                    command_subscription_qos(self.mode),
                    raw=True,
                )
            )
        clock = steady_clock()
        entities.append(self.create_timer(p["diagnostics_period_s"], self._publish_diagnostics, clock=clock))
        self._contract_pubs = [self._pub_piston, self._pub_pressure, self._pub_spool]
        self._started = self.mode != "lockstep"
        if self.mode == "lockstep":
            self._pub_clock = self.create_publisher(Clock, topics.CLOCK.name, CLOCK_QOS)
            entities.append(self._pub_clock)
            self._contract_pubs.append(self._pub_clock)
            self._progress_at_check = -1
            if not cycle:
                entities.append(self.create_timer(p["resend_period_s"], self._resend_if_stuck, clock=clock))
            self._gate = SubscriberGate(
                [
                    (self._pub_piston, int(p["min_subscribers.joint_states"])),
                    (self._pub_pressure, int(p["min_subscribers.load_pressure"])),
                    (self._pub_spool, int(p["min_subscribers.spool"])),
                    (self._pub_clock, int(p["min_subscribers.clock"])),
                ],
                settle_s=float(p["settle_s"]),
                timeout_s=float(p["startup_timeout_s"]),
            )
            self._start_timer = self.create_timer(0.02, self._start_when_matched, clock=clock)
            entities.append(self._start_timer)
        else:
            # Plant time stays 0-based (the load M(t) starts at 0); the schedule is steady-clock,
            # the stamps ROS time (stamp_ns).
            self._rig.start_ns = time.monotonic_ns()
            self._offset_ns = steady_offset_ns(self._ros_now_ns)
            # next_period (a read-update-write driver): main() runs run_driver_cycle, no timer.
            if not cycle and not self._next_period:
                entities.append(self.create_timer(self._period_ns * 1e-9, self._realtime_tick, clock=clock))
        affinity = set_cpu_affinity(p["cpus"])
        if not cycle and self.mode == "realtime":
            # (In the container the cycle thread has its own priority: eh_bringup.container.)
            tuning = apply_process_tuning("default", int(p["fifo_priority"]), int(p["cpu_latency_us"]))
            affinity = " ".join([affinity, *tuning])
        self.get_logger().info(
            f"mode={self.mode} period={config.control_period:g} s duration={p['duration_s']:g} s "
            f"load={config.disturbance.load_enabled} friction={config.disturbance.friction_enabled} "
            + affinity
        )

    def _release(self) -> None:
        """What cleanup releases: the timers, topics and the rig."""
        for entity in self._entities:
            if hasattr(entity, "cancel"):
                self.destroy_timer(entity)
            elif hasattr(entity, "publish"):
                self.destroy_publisher(entity)
            else:
                self.destroy_subscription(entity)
        self._entities = []
        self._contract_pubs = []
        self._rig = None

    def _declare(self) -> dict[str, Any]:
        specs = parameter_specs()
        values: dict[str, Any] = {}
        for name, (default, desc) in specs.items():
            values[name] = self.declare_parameter(name, default, desc).value
        check_declared(specs, values)
        check_node_values(values)
        return values

    def _on_robot_description(self, msg: String) -> None:
        """A URDF on robot_description: the end stops at its piston joint's limit from the next step."""
        try:
            limits = parse_robot_description(msg.data)
        except ParameterError as err:
            self.get_logger().error(f"robot_description topic ignored: {err}")
            return
        stops = replace(self._end_stops, lower=limits.lower, upper=limits.upper)
        self.rig.plant.set_end_stops(stops)
        self._end_stops = stops
        self.get_logger().info(f"end stops from robot_description: [{stops.lower:g}, {stops.upper:g}] m")

    # --- publishing ---------------------------------------------------------------------------

    def stamp_ns(self) -> int:
        """ROS-time stamp [ns] of the current period boundary (sim time in lockstep)."""
        return self.rig.now_ns() + self._offset_ns

    def _resync_stamps(self) -> None:
        """Real time: take the steady-to-ROS offset again when the clocks moved apart (a clock step)."""
        drift = self.get_clock().now().nanoseconds - time.monotonic_ns() - self._offset_ns
        if abs(drift) > _RESYNC_NS:
            self._offset_ns = steady_offset_ns(self._ros_now_ns)
            self._resyncs += 1

    def _schedule_ns(self, stamp: float) -> int:
        """The period boundary (schedule clock) a real-time command's ``stamp`` [s] answers."""
        start_ns = self.rig.start_ns
        k = round((round(stamp * 1e9) - self._offset_ns - start_ns) / self._period_ns)
        return start_ns + k * self._period_ns

    def _publish_sample(self) -> tuple[JointState, FluidPressure, JointState]:
        if self.mode == "realtime":
            self._resync_stamps()
        stamp = self.stamp_ns() * 1e-9
        out = self._messages
        if self.mode == "lockstep":
            # /clock first: a follower's TimeSource (use_sim_time) is at t_k before the samples stamped t_k.
            self._pub_clock.publish(conv.clock_msg(stamp, out[3]))
        m1, piston_velocity, m3, m4, spool_velocity = self.rig.reading()
        self._pub_piston.publish(conv.piston_msg(conv.PistonSample(stamp, m1, piston_velocity), out[0]))
        pressure = conv.PressureSample(stamp, m3)
        self._pub_pressure.publish(conv.load_pressure_msg(pressure, self._pressure_variance, out[1]))
        self._pub_spool.publish(conv.spool_msg(conv.SpoolSample(stamp, m4, spool_velocity), out[2]))
        return out[0], out[1], out[2]

    def _refused(self, refusal: str | None) -> None:
        """The plant refused a step's inputs (the rig held the valve centred instead): counted."""
        if refusal is not None:
            self._rejections.add("plant", conv.Rejection("out_of_range", refusal))

    # --- lockstep -----------------------------------------------------------------------------

    def _on_command(self, raw: bytes) -> None:
        if not self._active:
            return  # inactive: the valve stays centred
        parsed = conv.parse_command(raw, self._limits)
        if isinstance(parsed, conv.Rejection):
            self._rejections.add("servovalve_command", parsed)
            self.get_logger().warning(f"command rejected: {parsed}", throttle_duration_sec=1.0)
            if self.mode == "lockstep" and self._stamp_ns(raw) == self.stamp_ns():
                # The step must not stall on a bad command: advance with the valve centred.
                self._advance_lockstep(0.0)
            return
        if self.mode == "realtime":
            self.commands_received += 1
            self.rig.arrivals.append((time.monotonic_ns(), parsed.u, self._schedule_ns(parsed.stamp)))
            self.rig.last_command_wall = time.monotonic()
            return
        if round(parsed.stamp * 1e9) != self.stamp_ns():
            self._stale_commands += 1
            return
        self._advance_lockstep(parsed.u)

    @staticmethod
    def _stamp_ns(raw: bytes) -> int | None:
        """Stamp [ns] of a (rejected) command's bytes, None if even the header is unreadable."""
        try:
            stamp = decode_joint_state(raw).header.stamp
        except CdrError:
            return None
        return stamp.sec * 1_000_000_000 + stamp.nanosec

    def _advance_lockstep(self, u: float) -> None:
        if self.done:
            return
        self._refused(self.rig.step(u))
        if self._duration_ns and self.rig.now_ns() >= self._duration_ns:
            self.done = True
            return
        self._publish_sample()

    def _start_when_matched(self) -> None:
        """Lockstep: publish the first sample once every publisher has its subscribers (+ settle)."""
        if not self._active:
            return
        state = self._gate.poll(self.get_logger())
        if state == SubscriberGate.WAIT:
            return
        self._start_timer.cancel()
        if state == SubscriberGate.TIMED_OUT:
            self.failed = self.done = True
            return
        self._started = True
        # The throughput figure counts from the first step, not from process start-up.
        self._wall_start = time.monotonic()
        if not self._cycle:
            # (In the container's cycle the loop publishes every sample, the first one too.)
            self._publish_sample()

    def _resend_if_stuck(self) -> None:
        if self.done or not self._started or not self._active:
            return
        if self.rig.steps == self._progress_at_check:
            self._resends += 1
            self._publish_sample()
        self._progress_at_check = self.rig.steps

    # --- real time ----------------------------------------------------------------------------

    def restart_schedule(self) -> None:
        """Real time: the period schedule continues from now (the plant time does not jump): after an
        activation, or when a loop starts driving the node, the wait since construction is not a run of
        late periods."""
        rig = self.rig
        rig.start_ns = time.monotonic_ns() - rig.steps * self._period_ns
        self._offset_ns = steady_offset_ns(self._ros_now_ns)

    def _ros_now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    @property
    def driver_cycle(self) -> bool:
        """Real time in its own process with ``command_timing: next_period`` (see run_driver_cycle)."""
        return self._next_period and not self._cycle

    def latch_commands(self, boundary_ns: int) -> None:
        """The commands taken at the boundary ``boundary_ns`` (steady) arrived before it (SimulatedRig)."""
        self.rig.latch_commands(boundary_ns)

    def realtime_tick(self) -> None:
        """One real-time tick: integrate the elapsed periods and publish the newest sample."""
        self._realtime_tick()

    def _realtime_tick(self) -> None:
        if not self._active:
            return
        rig = self.rig
        now_ns = time.monotonic_ns()
        if self._last_tick_ns:
            self._tick_gap_max_ns = max(self._tick_gap_max_ns, now_ns - self._last_tick_ns)
        self._last_tick_ns = now_ns
        due = (now_ns - rig.start_ns) // self._period_ns
        if rig.timed_out(self._command_timeout):
            if rig.u_stamp_ns >= 0:
                self._command_timeouts += 1
                self._last_centred_s = now_ns * 1e-9
            rig.u = 0.0
            rig.u_stamp_ns = -1
        # Catch up at most 100 periods per tick; beyond that the sim time slips (counted).
        behind = due - rig.steps
        for _ in range(min(behind, 100)):
            held, switch = rig.take_commands()
            rig.count_command_delay()
            self._refused(rig.step(held, rig.u, switch))
        if behind > 100:
            rig.start_ns += (behind - 100) * self._period_ns
        self._publish_sample()

    def destroy_node(self) -> None:
        """Wait (bounded) until the reliable subscribers acknowledged the last samples, then destroy."""
        end = time.monotonic() + self._flush_timeout
        for pub in self._contract_pubs:
            left = max(0.0, end - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=round(left * 1e9))):
                self.get_logger().warning(f"{pub.topic_name}: last samples not acknowledged in time")
        super().destroy_node()

    # --- the container's cycle (eh_msgs_py.interfaces.Hardware) ------------------------------

    @property
    def started(self) -> bool:
        """Lockstep: the subscribers matched (the first sample may go out); real time: always."""
        return bool(self._started)

    @property
    def active(self) -> bool:
        """The lifecycle state is active (samples flow, commands apply)."""
        return self._active

    @property
    def period_ns(self) -> int:
        """Control period [ns]."""
        return self._period_ns

    @property
    def substeps(self) -> int:
        """Integration sub-steps per period (the resolution of a command's arrival time)."""
        return self.rig.plant.substeps

    def now_ns(self) -> int:
        """The current period boundary [ns] on the schedule's clock (sim time, or steady time in real
        time: a deadline, not a stamp; the stamp is :meth:`stamp_ns`)."""
        return self.rig.now_ns()

    def read(self) -> tuple[JointState, FluidPressure, JointState]:
        """Publish the sample at the current period boundary and return its messages (piston,
        load pressure, spool; reused by the next call)."""
        return self._publish_sample()

    def write(self, u: float | None, switch_substeps: int = 0, late: bool = False) -> None:
        """Advance one period with the command that arrived ``switch_substeps`` sub-steps into it.

        ``u`` None: no command this period (the held one stays; in real time the valve centres
        once none came for ``command_timeout_s``). ``late``: a period the loop missed, whose
        physics is caught up with the held command (counted as ``late_periods_total``).
        """
        if self.done:
            return
        timeout = self._command_timeout if self.mode == "realtime" else None
        self._refused(self.rig.write(u, switch_substeps, late, timeout))
        if self._duration_ns and self.rig.now_ns() >= self._duration_ns:
            self.done = True

    def take_clock(self) -> RosClock | None:
        """The simulator owns time (it publishes /clock): no clock to take."""
        return None

    # --- diagnostics --------------------------------------------------------------------------

    def diagnostics_channel(self) -> DiagnosticsChannel | None:
        """HostedNode.final_report: the report goes out on /diagnostics (configured only)."""
        return (self._pub_diag, self._publish_diagnostics) if self._rig is not None else None

    def _publish_diagnostics(self) -> None:
        rig = self._rig
        if rig is None:
            return  # a timer event queued before cleanup destroyed the timer
        wall = time.monotonic() - self._wall_start
        sim = rig.steps * self._period_ns * 1e-9
        recent, values = self._rejections.window()
        status_values: dict[str, object] = {
            diag.KEY_MODE: self.mode,
            "sim_time_s": sim,
            "steps_total": rig.steps,
            "sim_seconds_per_wall_second": sim / wall if wall > 0 else 0.0,
            "resends_total": self._resends,
            "stale_commands_total": self._stale_commands,
            **(
                {"late_periods_total": rig.late_periods, "centred_total": rig.centred}
                if self._cycle
                else {"command_timing": "next_period" if self._next_period else "arrival"}
            ),
            **({"superseded_commands_total": rig.superseded} if self.mode == "realtime" else {}),
            **dict(zip(diag.COMMAND_DELAY_KEYS, rig.command_delays, strict=True)),
            diag.KEY_COMMAND_TIMEOUTS_TOTAL: self._command_timeouts,
            diag.KEY_LAST_CENTRED: self._last_centred_s,
            diag.KEY_LAST_COMMAND: rig.last_command_wall,
            diag.KEY_TICK_GAP_MAX: self._tick_gap_max_ns * 1e-9,
            **({"stamp_resyncs_total": self._resyncs} if self.mode == "realtime" else {}),
            "end_stops": "on" if self._end_stops.enabled else "off",
            "end_stop_lower_m": self._end_stops.lower,
            "end_stop_upper_m": self._end_stops.upper,
            # The process's own CPU time, for the bringup's summary after this process has exited.
            diag.KEY_PROCESS_CPU: sum(os.times()[:2]),
            **values,
            diag.KEY_NODE: self.get_fully_qualified_name(),
        }
        self._tick_gap_max_ns = 0
        level = diag.WARN if recent else diag.OK
        message = f"{recent} rejected messages" if recent else "running"
        status = diag.make_status(
            diag.status_name(self.get_name(), diag.PLANT_TASK),
            level,
            message,
            status_values,
            hardware_id=diag.PLANT_HARDWARE_ID,
        )
        self._pub_diag.publish(diag.make_array(self.stamp_ns() * 1e-9, [status]))


DRAIN_MAX_EVENTS = 16
"""run_driver_cycle: at most this many executor events handled at one boundary."""


def run_driver_cycle(node: PlantSimNode, executor: Executor) -> None:
    """Real time, ``command_timing: next_period``: the simulator as a read-update-write driver.

    One thread, on absolute steady-clock boundaries: sleep to t_k; take every
    command received meanwhile (they act from t_k on: the write); integrate
    the elapsed period(s) and publish the sample at t_k (the read); then the
    executor's other work. Without this loop an rclpy timer's late ticks and
    the executor's event order let commands that had arrived wait a further
    period (measured: most commands two or more periods late with the timer).
    """
    executor.add_node(node)
    period = node.period_ns
    node.restart_schedule()  # the start-up is not a run of late periods
    try:
        while rclpy.utilities.ok() and not SHUTDOWN.is_set() and not node.done:
            if not node.active:
                # Inactive (lifecycle): no schedule to keep; the services and parameters stay served.
                executor.spin_once(timeout_sec=period * 1e-9)
                continue
            boundary = node.now_ns() + period
            now = time.monotonic_ns()
            if now < boundary:
                time.sleep((boundary - now) * 1e-9)
            for _ in range(DRAIN_MAX_EVENTS):
                received = node.commands_received
                executor.spin_once(timeout_sec=0.0)
                if node.commands_received == received:
                    break
            node.latch_commands(boundary)
            node.realtime_tick()
            executor.spin_once(timeout_sec=0.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.utilities.try_shutdown()


def main(args: list[str] | None = None) -> None:
    """Console script ``plant_sim_node`` (``ros2 run eh_plant_sim plant_sim_node``)."""
    node = start_node(PlantSimNode, "plant_sim_node", args)
    if node.autostart and not bring_up(node):
        node.destroy_node()
        sys.exit(1)
    executor = make_executor(str(node.get_parameter("executor").value))
    if node.driver_cycle:
        run_driver_cycle(node, executor)
    else:
        spin_until(node, executor, lambda: node.done)
    if node.failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
