"""rclpy node of the tracking controller: the law on a 1 kHz tick, a watchdog, loop statistics.

Subscribes to ``joint_states``, ``load_pressure``, ``spool`` and
``reference``; publishes ``servovalve_command`` and /diagnostics. Every
message goes through :mod:`eh_msgs_py.conversions`; a rejected one is
counted per reason, logged (throttled) and marks its topic invalid until
the next valid message.

One code path, the step of :class:`eh_controller.core.cycle.Cycle`
(:meth:`~eh_controller.core.cycle.Cycle.tick`), computes a command; what
calls it depends on the mode:

- ``lockstep``: event-driven. When the piston, pressure and spool samples
  carry the same stamp t_k (newer than the last command) and a reference
  sample stamped t_k has arrived (the reference node sends it ahead, one
  step early by default, so the last few are kept by stamp), the step runs
  for t_k and the command is stamped t_k. A repeated sample for an
  already answered t_k (the simulator re-sending during discovery) gets the
  same command again; the law is not stepped twice.
- ``realtime``, ``timing = sensor`` (the preset): the step runs as soon as
  the three sensor samples of a new stamp are in, with the newest reference
  moved to that stamp (``align_reference``); a steady-clock timer at
  ``control_rate_hz`` fills in (the watchdog, the safe command) when no
  such step came for 1.5 periods. A plant applies a command at its next
  period, so this answers each sample within its period far more often
  than a free-running tick (README, "The ROS loop").
- ``realtime``, ``timing = timer`` or ``loop``: a steady-clock tick at
  ``control_rate_hz`` uses the newest samples, from an rclpy timer or from
  a dedicated deadline loop (message handling until ``busy_tail_s`` before
  the deadline, then a busy wait), see :func:`run_deadline_loop`.

Time: stamps are ROS time (the node's clock: the system clock in real time,
the simulator's /clock in lockstep). A real-time command carries its
measurement's stamp; the stamps only align the reference with the sensors
(:meth:`ReferenceSample.at`). Staleness in real time is judged on the
steady clock from each input's ARRIVAL time, so a step of the system clock
(here or at a driver) neither trips the watchdog nor hides a stalled input
behind stamps that look fresh; the stamp window (``max_stamp_lead_s``,
``max_stamp_age_s`` around the local ROS time) only rejects absurd stamps
(zero, the monotonic clock, another epoch), and /diagnostics reports
``stamp_offset_s`` (the newest joint_states stamp minus the local ROS time
at its arrival: transport delay plus any clock offset). In lockstep the
watchdog checks the sample stamps against the step's sim time.

Watchdog: :class:`eh_controller.core.watchdog.Watchdog`, a pure state
machine (its module docstring has the states and the reasons). Every tick
the node gives it the four inputs' times (arrival on the steady clock in
real time, stamps in lockstep) and the inputs whose last message was
rejected, and acts on its decision: step the law (after a reset when a
long fault has ended), publish the safe command (u = 0, spool centred) with
the law's integrators held, or, in real time, publish nothing for one check
while a sample that has just turned stale is confirmed (``stale_recheck``;
measured, README "The ROS loop"). A missing, invalid or stale (older than
``stale_timeout_s``) sample, or a law that reports a non-finite step, is a
fault: /diagnostics report ERROR with the reason. When the data is good
again, a fault of at most ``reset_after_s`` resumes at once with the held
integrators; a longer one waits ``recovery_ticks`` good ticks, then resets
and re-engages the law. The node logs the transitions the watchdog reports
and puts its counters on /diagnostics; the parameter callback reconfigures it.

Lifecycle (a managed node, rclpy.lifecycle, services ``~/change_state``
and ``~/get_state``): constructed, it has declared its parameters and
opened nothing (unconfigured). configure: the parameters are read and
checked, the law built and warmed up, topics and timers opened (inactive:
inputs are read, no command goes out). activate: the law starts from a
reset state and the watchdog from ``init`` (the safe command until all four
inputs are good, then the law engages); commands flow. deactivate: the
safe command once, then no command. cleanup releases everything
(unconfigured again); shutdown does too, from any state, with the safe
command first when active. An exception in a control step is logged and
answered with the safe command. The console script configures and
activates at once unless ``autostart`` is false; the container
(eh_bringup.container) does before its cycle starts.

Parameters (:mod:`eh_controller.parameters`, declared once as data) carry
descriptions and ranges and are validated when set: an invalid value (or a
controller kind/preset/override the core refuses) is rejected with the
reason and the running law stays untouched.

The modules: this one is the lifecycle, the wiring and the ROS I/O (parsing
messages, publishing commands); the per-period work (the input latch and
the one step every trigger calls) is :mod:`eh_controller.core.cycle`,
without rclpy; the law is built in :mod:`eh_controller.law`, the deadline
loop is :mod:`eh_controller.loop`, the /diagnostics report
:mod:`eh_controller.status`. No mathematics here: the law is
:mod:`eh_controller.core`.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import rclpy
import rclpy.utilities
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult  # type: ignore[import-untyped]
from rclpy.clock import Clock
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger  # type: ignore[import-untyped]

from eh_controller import parameters
from eh_controller.core.cycle import Cycle, CycleSettings, stamp_ns, steady_now
from eh_controller.core.estop import EStopLatch, EStopTransition
from eh_controller.core.plausibility import PlausibilityConfig
from eh_controller.core.watchdog import State
from eh_controller.law import build_law
from eh_controller.loop import run_deadline_loop
from eh_controller.parameters import declared_specs
from eh_controller.status import report, view_states
from eh_controller.views import ControllerViews
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.hosted import release_clock, send_final_report
from eh_msgs_py.params import ParameterError
from eh_msgs_py.qos import (
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    ESTOP_QOS,
    ROBOT_DESCRIPTION_QOS,
    sensor_subscription_qos,
)
from eh_msgs_py.robot_description import ROBOT_DESCRIPTION_TOPIC, parse_robot_description
from eh_msgs_py.runtime.clocks import ros_now, steady_clock
from eh_msgs_py.runtime.scheduling import apply_process_tuning, set_cpu_affinity
from eh_msgs_py.runtime.spinning import make_executor, spin_until
from eh_msgs_py.runtime.startup import bring_up, start_node
from eh_msgs_py.samples import Command, ReferenceSample
from eh_msgs_py.validation import RejectionCounter, dataclass_from_parameters, time_mode_of

__all__ = ["ControllerNode", "declared_specs", "main"]

COMMAND_FLUSH_TIMEOUT_S = 1.0
"""Longest wait for the reliable subscribers to acknowledge the last commands before the command
publisher goes (destroy_node, cleanup, shutdown, error) [s]: a writer destroyed first drops what it has
not delivered, the safe command included (seen once in a full test run: the lifecycle shutdown's safe
command and the law's last command never reached a subscriber in another process)."""
FINAL_REPORT_ACK_TIMEOUT_S = 0.5
"""How long :meth:`ControllerNode.final_report` waits for its report to be acknowledged [s]."""


class ControllerNode(LifecycleNode):
    """The controller process; see the module docstring (and "Lifecycle" there).

    Implements the container's protocols ``CycleController`` and ``HostedNode``
    (:mod:`eh_msgs_py.interfaces`).
    """

    core: Cycle
    """The input latch and the step (built at configure)."""

    def __init__(
        self,
        *,
        cycle: bool = False,
        reference_source: Callable[[float, Any], Any] | None = None,
        fed: bool = False,
    ) -> None:
        super().__init__("controller_node")
        self._cycle = cycle
        # The three sensor inputs handed over by an adapter in this process (cycle_input; the
        # ros2_control adapter of eh_bringup) instead of subscribed to; the timers as from DDS.
        self._fed = fed
        # In a container with the reference node (and the plant elsewhere): the reference sampled at
        # each piston sample's stamp, directly, instead of a 1 kHz topic (and its timer) between them.
        self._reference_source = reference_source
        self.command_sink: Callable[[Command], None] | None = None
        """Called with every published command (the container's cycle hands it to the simulator)."""
        # A parameter change (executor thread) never swaps the law in the middle of a step (loop thread).
        self._lock = threading.Lock()
        declared = parameters.declare(self)
        p = declared.values
        self._names = list(p)
        self._limits = declared.limits
        self._plausibility_config = declared.plausibility
        self._joint_limits_param = declared.joint_limits
        self._envelope_config = declared.envelope
        self.mode: str = time_mode_of(self, p["mode"])
        self.timing: str = p["timing"]
        self.period = 1.0 / float(p["control_rate_hz"])
        self.autostart: bool = p["autostart"]
        self._active = False
        self._configured = False
        self._entities: list[Any] = []
        self._pub_cmd: Any = None
        self._pub_diag: Any = None
        self._configure_error = ""
        self._limit_entries_reported = 0
        self._views: ControllerViews | None = None
        self._sent: Command | None = None
        self._log_path = ""
        # The e-stop latch lives as long as the node: no lifecycle transition resets it, only the
        # service. Its topic is transient local: a (re)subscribing controller gets the panel's state.
        self._estop = EStopLatch()
        self._estop_sub = self.create_subscription(Bool, topics.ESTOP.name, self._on_estop, ESTOP_QOS)
        self._estop_srv = self.create_service(Trigger, "~/reset_estop", self._on_reset_estop)

    parameter_specs = staticmethod(parameters.parameter_specs)
    """The parameters the node declares besides the dataclass groups (eh_bringup.run_check)."""
    _check_values = staticmethod(parameters.check_values)
    """The node's check of its plain values (eh_bringup.run_check calls it before a run)."""

    # --- HostedNode -----------------------------------------------------------------------------

    @property
    def failed(self) -> bool:
        """The controller runs on whatever comes (a fault is the safe command, not a failure)."""
        return False

    @property
    def configure_error(self) -> str:
        """Why the last configure failed (one line; empty: it did not)."""
        return self._configure_error

    @property
    def inputs_handled(self) -> int:
        """Input messages taken so far (the deadline loop polls again at once while this grows)."""
        return self.core.latch.inputs_handled if self._configured else 0

    @property
    def stats(self) -> diag.LoopStats:
        """The loop statistics of the step (the deadline loop restarts its period)."""
        return self.core.stats

    def final_report(self, wait_for_listener_s: float) -> None:
        """One last /diagnostics report with the run's totals, acknowledged (bounded), after waiting up
        to ``wait_for_listener_s`` for a listener (:func:`eh_msgs_py.hosted.send_final_report`)."""
        publisher = self._pub_diag
        if self._configured and publisher is not None:
            send_final_report((publisher, self.publish_diagnostics), wait_for_listener_s)

    def finish(self) -> None:
        """The end of the run: the per-tick log (``log_path``) written, if asked for."""
        self.write_log()

    def take_clock(self) -> Clock | None:
        """Lockstep in the container: this node's TimeSource lets go of it (its /clock subscription
        destroyed) and the clock the cycle sets to each sample's stamp is returned; None when it does
        not follow sim time (:func:`eh_msgs_py.hosted.release_clock`)."""
        return release_clock(self._time_source, self.get_clock())

    # --- lifecycle ----------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Parameters read (and checked), the law built and warmed up, topics and timers opened."""
        try:
            values = {name: self.get_parameter(name).value for name in self._names}
            parameters.check_values(values)
            limits = {n: v.value for n, v in self._parameters.items() if n.startswith("limits.")}
            self._limits = dataclass_from_parameters(
                conv.SensorLimits, "limits.", conv.SensorLimits(), limits
            )
            plausibility = {n: v.value for n, v in self._parameters.items() if n.startswith("plausibility.")}
            self._plausibility_config = dataclass_from_parameters(
                PlausibilityConfig, "plausibility.", PlausibilityConfig(), plausibility
            )
            self._joint_limits, self._limits_source = self._joint_limits_param, "joint_limits parameters"
            if values["robot_description"]:
                self._joint_limits = parse_robot_description(values["robot_description"])
                self._limits_source = "robot_description parameter"
            self._open(values)
        except (ParameterError, ValueError) as err:
            self.get_logger().error(f"configure failed: {err}")
            self._configure_error = " ".join(str(err).split())
            return TransitionCallbackReturn.FAILURE
        self._configured = True
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Commands flow: the law starts from a reset state, the watchdog from ``init`` (the safe command
        until the four inputs are good, then the law engages)."""
        with self._lock:
            self.core.restart(self._joint_limits)
            result = super().on_activate(state)
            self._active = True
            self._publish_view_state()
        self.get_logger().info("active: commands flow")
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The safe command once, then no command (inputs are still read)."""
        with self._lock:
            self._active = False
            self._publish_safe()
            self._publish_view_state()
            result = super().on_deactivate(state)
        self.get_logger().info("inactive: safe command sent, commands stopped")
        return result

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Topics, timers and the law released (back to unconfigured)."""
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: the safe command if active, then everything released."""
        if self._active:
            with self._lock:
                self._active = False
                self._publish_safe()
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A failed transition: the safe command if it can still go out, back to unconfigured."""
        with self._lock:
            if self._pub_cmd is not None and self._active:
                self._publish_safe()
            self._active = False
        self._close()
        return TransitionCallbackReturn.SUCCESS

    def _close(self) -> None:
        if not self._configured:
            return
        self._configured = False
        self._publish_view_state("unconfigured")
        self._views = None  # its publishers are among the entities
        self.remove_on_set_parameters_callback(self._on_set_parameters)
        self._flush_commands()
        for entity in self._entities:
            if entity is self._pub_cmd:
                self.destroy_lifecycle_publisher(entity)
            elif hasattr(entity, "cancel"):
                self.destroy_timer(entity)
            elif hasattr(entity, "publish"):
                self.destroy_publisher(entity)
            else:
                self.destroy_subscription(entity)
        self._entities = []
        self._pub_cmd = None

    def _open(self, p: dict[str, Any]) -> None:
        """What configure opens (the constructor's parameters ``p`` re-read)."""
        cycle = self._cycle
        self._kind: str = p["controller_kind"]
        self._preset: str = p["controller_preset"]
        self._design_from: str = p["design_from"]
        law, u_max = build_law(
            self._kind, self._preset, p["controller_overrides"], self.period, self._design_from
        )
        self._max_lead: float = p["max_stamp_lead_s"]
        self._max_age: float = p["max_stamp_age_s"]
        # cycle_input: the stamp window of the period being handed over (None: read the clock per message).
        self._period_window: conv.StampWindow | None = None
        self._rejections = RejectionCounter()
        self._limit_entries_reported = 0  # the envelope's entries at the last /diagnostics report
        self.core = Cycle(
            law,
            u_max,
            CycleSettings(self.mode == "lockstep", self.period, p["align_reference"], bool(p["log_path"])),
            watchdog=parameters.watchdog_config(p.__getitem__, self.mode == "realtime"),
            plausibility=self._plausibility_config,
            joint_limits=self._joint_limits,
            envelope=self._envelope_config,
            estop=self._estop,
            logger=self.get_logger(),
            rejections=self._rejections,
            emit=self._emit,
            ros_now=lambda: ros_now(self),
        )
        self._log_path = str(p["log_path"])
        self._command_msg = JointState()

        # Relative names: the namespace is the node's (``__ns``, launch ``namespace``). The command
        # publisher is a lifecycle one: it publishes only while active.
        self._pub_cmd = self.create_lifecycle_publisher(
            JointState, topics.SERVOVALVE_COMMAND.name, CONTROL_QOS
        )
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
        entities: list[Any] = [self._pub_cmd, self._pub_diag]
        # The decimated views for live watching (eh_msgs_py.views, eh-live).
        self._views = ControllerViews(self) if p["views"] else None
        if self._views is not None:
            entities.extend(self._views.publishers.values())
        # The URDF as ros2_control's controller manager takes it in Jazzy (robot_state_publisher's topic).
        entities.append(
            self.create_subscription(
                String, ROBOT_DESCRIPTION_TOPIC, self._on_robot_description, ROBOT_DESCRIPTION_QOS
            )
        )
        # raw=True: the four 1 kHz inputs arrive as CDR bytes, which the parsers decode with
        # eh_msgs_py.cdr (about 19 us a message cheaper than rclpy's message objects: see that module).
        # Sensors best effort in real time (a SensorDataQoS driver matches too), reliable in lockstep.
        sensor_qos = sensor_subscription_qos(self.mode)
        subscriptions = (
            (JointState, topics.JOINT_STATES, self._on_piston, sensor_qos),
            (FluidPressure, topics.LOAD_PRESSURE, self._on_pressure, sensor_qos),
            (JointState, topics.SPOOL, self._on_spool, sensor_qos),
            (JointState, topics.REFERENCE, self._on_reference, CONTROL_QOS),
        )
        # In the container's cycle the inputs come from the loop (update), not from DDS; with a
        # reference_source the reference does not come from DDS either.
        wanted: tuple[Any, ...] = (
            () if cycle else subscriptions[:3] if self._reference_source is not None else subscriptions
        )
        if self._fed:
            wanted = tuple(s for s in wanted if s[1] is topics.REFERENCE)
        for msg_type, topic, callback, qos in wanted:
            entities.append(self.create_subscription(msg_type, topic.name, callback, qos, raw=True))
        clock = steady_clock()
        self._diagnostics_period = float(p["diagnostics_period_s"])
        self._next_diagnostics = 0.0
        # Publishing /diagnostics costs about 0.4 ms of Python; a timer would fire at a random phase
        # and delay the tick behind it, so the deadline loop does it right after a tick instead.
        if not (self.mode == "realtime" and self.timing == "loop"):
            entities.append(
                self.create_timer(self._diagnostics_period, self.publish_diagnostics, clock=clock)
            )
        if self.mode == "realtime" and self.timing == "timer" and not cycle:
            entities.append(self.create_timer(self.period, self.realtime_tick, clock=clock))
        # timing sensor: a step as soon as a new sensor sample is complete; the timer only fills in
        # (watchdog, safe command) when none came for 1.5 periods.
        if self.mode == "realtime" and self.timing == "sensor" and not cycle:
            entities.append(self.create_timer(self.period, self._sensor_fill_in, clock=clock))
        self._entities = entities
        self.add_on_set_parameters_callback(self._on_set_parameters)
        latency = int(p["cpu_latency_us"]) if self.mode == "realtime" else -1
        notes = apply_process_tuning(p["gc_mode"], p["fifo_priority"], latency)
        if affinity := set_cpu_affinity(p["cpus"]):
            notes.append(affinity)
        self.get_logger().info(
            f"mode={self.mode} timing={self.timing} law={self._kind}/{self._preset} "
            f"rate={1.0 / self.period:g} Hz stale_timeout={self.core.watchdog.config.stale_timeout_s:g} s "
            + (", ".join(notes) if notes else "")
        )

    # --- parameters at run time -----------------------------------------------------------------

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a run-time change as a whole; apply it only if every part is accepted."""
        changes = {param.name: param.value for param in params}
        core = self.core
        try:
            limits = dataclass_from_parameters(conv.SensorLimits, "limits.", self._limits, changes)
            plausibility = dataclass_from_parameters(
                PlausibilityConfig, "plausibility.", self._plausibility_config, changes
            )
            watchdog = parameters.watchdog_config(
                lambda name: changes.get(name, self.get_parameter(name).value), self.mode == "realtime"
            )
            stale = watchdog.stale_timeout_s
            age = float(changes.get("max_stamp_age_s", self._max_age))
            if stale >= age:
                raise ParameterError(f"stale_timeout_s: {stale:g} s must be below max_stamp_age_s {age:g} s")
            law = None
            if {"controller_kind", "controller_preset", "controller_overrides"} & changes.keys():
                kind = str(changes.get("controller_kind", self._kind))
                preset = str(changes.get("controller_preset", self._preset))
                overrides = str(
                    changes.get("controller_overrides", self.get_parameter("controller_overrides").value)
                )
                law = (*build_law(kind, preset, overrides, self.period, self._design_from), kind, preset)
        except ParameterError as err:
            self.get_logger().warning(f"parameter change rejected: {err}")
            return SetParametersResult(successful=False, reason=str(err))
        with self._lock:
            self._limits = limits
            self._plausibility_config = plausibility
            if self._configured:
                core.plausibility.reconfigure(plausibility)
            # The watchdog keeps its state (a fault or a recovery in progress goes on under the new settings).
            core.watchdog.reconfigure(watchdog)
            self._max_age = age
            self._max_lead = float(changes.get("max_stamp_lead_s", self._max_lead))
            core.settings.align_reference = bool(
                changes.get("align_reference", core.settings.align_reference)
            )
            if law is not None:
                # A new law starts from a reset state; the next tick uses it.
                core.law, core.u_max, self._kind, self._preset = law
                core.law.reset()
                self.get_logger().info(f"controller switched to {self._kind}/{self._preset}")
        return SetParametersResult(successful=True)

    # --- inputs: parsed here, latched in the core, then the event-driven trigger ----------------

    def _window(self) -> conv.StampWindow | None:
        # In lockstep the sim time is whatever the simulator says; only real time has a clock to check.
        if self.mode == "lockstep":
            return None
        if self._period_window is not None:
            return self._period_window
        return conv.StampWindow(ros_now(self), self._max_age, self._max_lead)

    def _on_piston(self, raw: bytes) -> None:
        window = self._window()
        parsed = conv.parse_piston(raw, self._limits, window)
        if self.core.take_piston(parsed, None if window is None else window.now):
            assert isinstance(parsed, conv.PistonSample)
            if self._reference_source is not None:
                reference = self._reference_source(parsed.stamp, raw)
                if reference is not None:
                    self._on_reference(reference)
            self._try_step(repeat_of=stamp_ns(parsed.stamp))

    def _on_pressure(self, raw: bytes) -> None:
        if self.core.latch.take_pressure(conv.parse_load_pressure(raw, self._limits, self._window())):
            self._try_step()

    def _on_spool(self, raw: bytes) -> None:
        if self.core.latch.take_spool(conv.parse_spool(raw, self._limits, self._window())):
            self._try_step()

    def _on_reference(self, raw: bytes) -> None:
        if self.core.latch.take_reference(conv.parse_reference(raw, self._limits, self._window())):
            self._try_step()

    def _try_step(self, repeat_of: int | None = None) -> None:
        """After an input: the event-driven step of lockstep or of ``timing: sensor``, if it is due."""
        core = self.core
        if self.mode == "lockstep":
            again = core.answered(repeat_of)
            if again is not None:
                # A repeated sample (the simulator re-sending during discovery): the same command again.
                self._pub_cmd.publish(conv.command_msg(again))
            elif (now := core.lockstep_due()) is not None:
                self.control_step(now)
        elif self.timing == "sensor" or self._cycle:
            now = steady_now()
            if core.sensor_due(now):
                self.control_step(now)

    def update(
        self,
        reference: JointState | None,
        piston: JointState,
        pressure: FluidPressure | None,
        spool: JointState,
    ) -> Command | None:
        """The container's period (``CycleController``): the reference and the three sensor messages of
        one sample, in that order, through the same parsers and checks as from DDS; the step runs on the
        last of them. The command published in this call and handed to :attr:`command_sink` (None: no
        step; a lockstep repeat of an answered stamp is published again but not returned)."""
        # One ROS time for the stamp checks of the period's four messages (they were taken within tens
        # of microseconds; reading the clock for each cost about 20 us a period in real time).
        self._period_window = self._window()
        self._sent = None
        self._poll_estop()
        try:
            if reference is not None:
                self._on_reference(reference)
            self._on_piston(piston)
            if pressure is not None:  # an adapter's pressure topic without a new sample this period
                self._on_pressure(pressure)
            self._on_spool(spool)
        finally:
            self._period_window = None
        return self._sent

    def cycle_input(self, reference: Any, piston: Any, pressure: Any, spool: Any) -> None:
        """:meth:`update` for the callers that take the command from :attr:`command_sink`."""
        self.update(reference, piston, pressure, spool)

    # --- the triggers of the step -----------------------------------------------------------------

    def realtime_tick(self) -> None:
        """One real-time tick on the steady clock (timing timer, loop)."""
        self.control_step(steady_now())

    def _sensor_fill_in(self) -> None:
        """timing sensor: the 1 kHz timer steps (watchdog included) only when the sensors fell silent."""
        core = self.core
        now = steady_now()
        if not core.fill_in_due(now):
            return
        running = core.watchdog.state is State.RUNNING
        self.control_step(now)
        if running and core.latch.sensor_arrivals >= 3 and core.data_good:
            # Sensor messages keep coming but never three with one stamp: a driver stamping its
            # topics differently (a driver slower than the control rate does not land here).
            self.get_logger().warning(
                "no new sample with one stamp on joint_states, load_pressure and spool for 1.5 periods; "
                "stepping on the timer (a driver must stamp all three with the sampling time)",
                throttle_duration_sec=5.0,
            )

    def control_step(self, now: float) -> None:
        """The step for ``now`` [s] (sim time in lockstep, steady time in real time): only while active,
        under the lock a parameter change takes; never raises on data (:meth:`Cycle.tick`)."""
        with self._lock:
            if self._active:
                self.core.tick(now)

    def _emit(self, command: Command, measurement: Any, reference: ReferenceSample | None) -> None:
        """A command of the core out: published, handed to :attr:`command_sink`, on the views."""
        self._pub_cmd.publish(conv.command_msg(command, self._command_msg))
        if self.command_sink is not None:
            self.command_sink(command)
        self._sent = command
        if self._views is not None and measurement is not None:
            assert reference is not None
            self._views.step(
                measurement.stamp,
                reference.r,
                measurement.piston_position,
                command.u,
                measurement.spool_position,
                measurement.load_pressure,
            )

    def _publish_safe(self) -> None:
        """The safe command (u = 0, spool centred), once, if the publisher is there; the caller holds
        the lock."""
        if self._pub_cmd is not None:
            self.core.safe()

    def send_safe_command(self) -> None:
        """Publish the safe command once (u = 0, spool centred): the last word of a stopping controller,
        so the valve is not left open at the last command until the driver's own timeout."""
        if self.mode != "realtime" or not self._active:
            return  # lockstep: the simulator owns time and stops the plant itself; inactive: sent already
        with self._lock:
            # Stamped now (ROS time): it answers no measurement, and may come long after the last one.
            self._publish_safe()

    # --- e-stop and robot description -------------------------------------------------------------

    def _on_estop(self, msg: Bool) -> None:
        """A message of the operator's panel on ``estop`` (true: engaged)."""
        with self._lock:
            transition = self._estop.input(bool(msg.data), steady_now())
        if transition is not None:
            self._estop_changed(transition)

    def _poll_estop(self) -> None:
        """The container's cycle: take the e-stop messages now, at the start of the period (its executor
        is polled only every few periods, which would delay an e-stop by as many). A take from the empty
        subscription costs 15-20 us a period (measured on the loaded 2-core VM, 2026-12-21)."""
        handle = self._estop_sub.handle
        with handle:
            while (taken := handle.take_message(Bool, False)) is not None:
                self._on_estop(taken[0])

    def _on_reset_estop(self, request: Any, response: Any) -> Any:
        """``~/reset_estop`` (std_srvs/Trigger): clear the latch, refused while the panel says engaged."""
        with self._lock:
            before = self._estop.state
            response.success, response.message = self._estop.reset()
            after = self._estop.state
        if after is not before:
            self._estop_changed(EStopTransition(after, response.message))
        elif not response.success:
            self.get_logger().warning(f"~/reset_estop {response.message}")
        return response

    def _estop_changed(self, transition: EStopTransition) -> None:
        """Log a transition of the latch; /diagnostics reports it in the next periodic report (the state,
        and the engagement and reset counters, so that a state shorter than a report period shows)."""
        if transition.state == "engaged":
            self.get_logger().error(transition.note)
        else:
            self.get_logger().warning(transition.note)

    def _on_robot_description(self, msg: String) -> None:
        """A URDF on the robot_description topic: its piston joint's limits from the next step on."""
        try:
            limits = parse_robot_description(msg.data)
        except ParameterError as err:
            self.get_logger().error(f"robot_description topic ignored: {err}")
            return
        with self._lock:
            self._joint_limits, self._limits_source = limits, "robot_description topic"
            self.core.envelope.reconfigure(limits, self.core.envelope.config)
        self.get_logger().info(
            f"limits from the robot_description topic: stroke [{limits.lower:g}, {limits.upper:g}] m, soft "
            f"[{limits.soft_lower:g}, {limits.soft_upper:g}] m, velocity {limits.velocity:g} m/s"
        )

    # --- the end, the log, diagnostics ------------------------------------------------------------

    def destroy_node(self) -> None:
        """Send the safe command (real time), wait (at most COMMAND_FLUSH_TIMEOUT_S) until the reliable
        subscribers (the recorder) acknowledged the last commands, then destroy. A last /diagnostics
        report goes out first, so the final status carries the whole run (a short lockstep run may end
        between two reports)."""
        self.send_safe_command()
        if self._configured:
            self.publish_diagnostics()
        self._flush_commands()
        super().destroy_node()

    def _flush_commands(self) -> None:
        """Wait (at most COMMAND_FLUSH_TIMEOUT_S) until the reliable subscribers acknowledged the commands
        sent, so that destroying the publisher does not drop the last ones."""
        timeout = Duration(nanoseconds=round(COMMAND_FLUSH_TIMEOUT_S * 1e9))
        if self._pub_cmd is not None and not self._pub_cmd.wait_for_all_acked(timeout):
            self.get_logger().warning(f"{self._pub_cmd.topic_name}: last commands not acknowledged in time")

    def write_log(self) -> None:
        """Write the per-tick log (``log_path``), if asked for."""
        if self._log_path:
            self.core.log.write(self._log_path)

    def after_tick(self) -> None:
        """Deadline loop: the /diagnostics report when due, in the slack right after a tick."""
        now = time.monotonic()
        if now >= self._next_diagnostics or self.core.report_now:
            self.core.report_now = False
            self._next_diagnostics = now + self._diagnostics_period
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        """One /diagnostics report: watchdog state and the loop statistics of the window.

        Nothing once the node is unconfigured or finalized: a timer event already queued when
        ``_close`` destroyed the timer and the publisher still comes (the EventsExecutor runs it),
        and publishing on the destroyed publisher raised ``InvalidHandle`` and ended the process
        right after a shutdown transition (seen once in CI: the next GetState call went unanswered).
        """
        if not self._configured:
            return
        recent, rejected = self._rejections.window()
        level, message, values = report(
            self.core,
            mode=self.mode,
            timing=self.timing,
            law=f"{self._kind}/{self._preset}",
            limits_source=self._limits_source,
            recent_rejections=recent,
            rejected=rejected,
            node=self.get_fully_qualified_name(),
            limit_entries_reported=self._limit_entries_reported,
        )
        self._limit_entries_reported = self.core.envelope.limit_entries
        status = diag.make_status(
            diag.status_name(self.get_name(), diag.CONTROLLER_TASK), level, message, values
        )
        # The report's time: system time, or in lockstep the sim time of /clock (use_sim_time).
        now = ros_now(self)
        self._pub_diag.publish(diag.make_array(now, [status]))
        if self._views is not None:
            self._views.publish_state(now, level, message, self.view_states(), values)

    def view_states(self, lifecycle: str = "") -> dict[str, object]:
        """The loop's states for view/state (:func:`eh_controller.status.view_states`)."""
        return view_states(self.core, lifecycle or ("active" if self._active else "inactive"))

    def _publish_view_state(self, lifecycle: str = "") -> None:
        """view/state at once (a lifecycle transition), not waiting for the next report."""
        if self._views is None:
            return
        states = self.view_states(lifecycle)
        running = states["lifecycle"] == "active" and self.core.watchdog.state is State.RUNNING
        level = diag.OK if running else diag.WARN
        self._views.publish_state(ros_now(self), level, str(states["lifecycle"]), states)


if TYPE_CHECKING:
    from eh_msgs_py.interfaces import CycleController

    def _is_a_cycle_controller(node: ControllerNode) -> CycleController:
        return node  # mypy: ControllerNode implements CycleController (and so HostedNode)


def main(args: list[str] | None = None) -> None:
    """Console script ``controller_node`` (``ros2 run eh_controller controller_node``)."""
    node = start_node(ControllerNode, "controller_node", args)
    if node.autostart and not bring_up(node):
        node.destroy_node()
        rclpy.utilities.try_shutdown()
        # The reason last, alone on its line (eh-bringup shows it as the run's last line).
        print(
            f"controller_node: configure failed: {node.configure_error or 'see the log above'}",
            file=sys.stderr,
        )
        sys.exit(1)
    executor = make_executor(str(node.get_parameter("executor").value))
    try:
        if node.mode == "realtime" and node.timing == "loop":
            tail = float(node.get_parameter("busy_tail_s").value)
            run_deadline_loop(node, executor, tail, float(node.get_parameter("poll_period_s").value))
            node.destroy_node()
            rclpy.utilities.try_shutdown()
        else:
            spin_until(node, executor, lambda: False)
    finally:
        node.write_log()


if __name__ == "__main__":
    main()
