"""rclpy node of the tracking controller: the law on a 1 kHz tick, a watchdog, loop statistics.

Subscribes to ``joint_states``, ``load_pressure``, ``spool`` and
``reference``; publishes ``servovalve_command`` and /diagnostics. Every
message goes through :mod:`eh_msgs_py.conversions`; a rejected one is
counted per reason, logged (throttled) and marks its topic invalid until
the next valid message.

One code path, :meth:`ControllerNode.control_step`, computes a command;
what calls it depends on the mode:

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

Parameters are declared with descriptions and ranges and validated when
set: an invalid value (or a controller kind/preset/override the core
refuses) is rejected with the reason and the running law stays untouched.
No mathematics here: the law is :mod:`eh_controller.core`.
"""

from __future__ import annotations

import csv
import math
import sys
import threading
import time
from array import array
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import rclpy
import rclpy.utilities
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult  # type: ignore[import-untyped]
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger  # type: ignore[import-untyped]

from eh_controller.core.base import SAFE_COMMAND, Controller
from eh_controller.core.envelope import Envelope, EnvelopeConfig, EnvelopeState
from eh_controller.core.estop import EStopLatch, EStopTransition
from eh_controller.core.plausibility import Plausibility, PlausibilityConfig
from eh_controller.core.registry import CONTROLLER_KINDS, build_controller, load_controller_config
from eh_controller.core.watchdog import Action, Decision, Event, State, Watchdog, WatchdogConfig
from eh_controller.views import ControllerViews
from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.executors import (
    EXECUTORS,
    GC_MODES,
    SHUTDOWN,
    apply_process_tuning,
    bring_up,
    make_executor,
    ros_now,
    set_cpu_affinity,
    spin_until,
    start_node,
    steady_clock,
    steady_now,
)
from eh_msgs_py.params import ParameterError, yaml_error_text
from eh_msgs_py.qos import (
    CONTROL_QOS,
    DIAGNOSTICS_QOS,
    ESTOP_QOS,
    ROBOT_DESCRIPTION_QOS,
    sensor_subscription_qos,
)
from eh_msgs_py.robot_description import ROBOT_DESCRIPTION_TOPIC, JointLimits, parse_robot_description
from eh_msgs_py.samples import Command, Measurement, ReferenceSample
from eh_msgs_py.validation import (
    ParamSpecs,
    RejectionCounter,
    check_declared,
    check_node_values,
    cpu_latency_specs,
    dataclass_from_parameters,
    dataclass_specs,
    declare_dataclass,
    descriptor,
    node_specs,
    time_mode_of,
)

TIMINGS = ("timer", "loop", "sensor")
LOG_COLUMNS = ("t", "stamp", "r", "x1", "x2", "x3", "x4", "u", "ok")
"""Per tick: tick time t [s] (steady clock in real time, sim time in lockstep) and the joint_states stamp
[s] (ROS time), r (at the stamp in real time), the measurement, the command and whether the law produced
it."""
"""Columns of the per-tick CSV log (``log_path``): time [s], r [m], x1..x4 (SI), u [-], ok (1/0)."""

KEY_STAMP_OFFSET = "stamp_offset_s"
"""/diagnostics (real time): newest joint_states stamp minus the local ROS time at its arrival [s]."""
_INPUTS = ("joint_states", "load_pressure", "spool", "reference")
_REFERENCE_BUFFER = 128
COMMAND_FLUSH_TIMEOUT_S = 1.0
"""Longest wait for the reliable subscribers to acknowledge the last commands before the command
publisher goes (destroy_node, cleanup, shutdown, error) [s]: a writer destroyed first drops what it has
not delivered, the safe command included (seen once in a full test run: the lifecycle shutdown's safe
command and the law's last command never reached a subscriber in another process)."""
_MAX_ALIGN_S = 0.1
"""Real time: the largest stamp difference over which the reference is moved to the measurement's
stamp; beyond it (a clock step between the reference's and the driver's stamps) it is used as sampled."""
_MAX_ALIGN_NS = round(_MAX_ALIGN_S * 1e9)
"""Lockstep: how many reference samples (by stamp) are kept for steps still to come."""


def _stamp_ns(seconds: float) -> int:
    return round(seconds * 1e9)


def _parse_overrides(text: str) -> dict[str, Any]:
    """The ``controller_overrides`` parameter: a YAML mapping (empty string: none)."""
    if not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ParameterError(
            f"controller_overrides: invalid YAML ({yaml_error_text(err)}); accepted a YAML mapping of "
            "config paths, e.g. '{u_max: 0.008}'"
        ) from None
    if not isinstance(data, Mapping):
        raise ParameterError("controller_overrides: expected a YAML mapping, e.g. '{u_max: 0.008}'")
    return dict(data)


def build_law(
    kind: str, preset: str, overrides_text: str, sample_time: float, design_from: str = ""
) -> tuple[Controller, float]:
    """(controller, u_max) from the core's registry; ParameterError with the reason if refused.

    ``design_from``: a plant file whose model the design uses (empty: the preset's model).
    """
    overrides = _parse_overrides(overrides_text)
    try:
        config = load_controller_config(kind, preset or None, overrides, design_from or None)
        controller = build_controller(config, sample_time)
    except (ValueError, KeyError, FileNotFoundError) as err:
        raise ParameterError(str(err).strip("'\"")) from None
    # A throwaway step and hold load (or compile) the law's numba kernels now, not in the first tick
    # or at the first fault of the run: measured 690 ms for the first step, 7.7 ms for the first hold.
    controller.step(Measurement(0.0, 0.0, 0.0, 0.0, 0.0), ReferenceSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    controller.hold()
    controller.reset()
    return controller, float(config.u_max)


def check_law_config(kind: str, preset: str, overrides_text: str, design_from: str = "") -> None:
    """ParameterError (one line, naming the parameter) unless the law's configuration loads: what
    :func:`build_law` reads before its synthesis and warm-up."""
    try:
        load_controller_config(kind, preset or None, _parse_overrides(overrides_text), design_from or None)
    except (ValueError, KeyError, FileNotFoundError) as err:  # ParameterError is a ValueError
        text = str(err).strip("'\"") if isinstance(err, KeyError) else str(err)
        raise ParameterError(" ".join(text.split())) from None


class ControllerNode(LifecycleNode):
    """The controller process; see the module docstring (and "Lifecycle" there)."""

    _law: Controller
    _watchdog: Watchdog
    _envelope: Envelope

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
        p = self._declare()
        self._names = list(p)
        self.mode: str = time_mode_of(self, p["mode"])
        self.timing: str = p["timing"]
        self.period = 1.0 / float(p["control_rate_hz"])
        self.autostart: bool = p["autostart"]
        self._active = False
        self._configured = False
        self._entities: list[Any] = []
        self._pub_cmd: Any = None
        self._log = array("d")
        self._last_command: Command | None = None
        self.configure_error = ""
        """Why the last configure failed (one line; empty: it did not)."""
        self._views: ControllerViews | None = None
        self.inputs_handled = 0
        """Input messages taken so far (the deadline loop polls again at once while this grows)."""
        # The e-stop latch lives as long as the node: no lifecycle transition resets it, only the
        # service. Its topic is transient local: a (re)subscribing controller gets the panel's state.
        self._estop = EStopLatch()
        self._estop_sub = self.create_subscription(Bool, topics.ESTOP.name, self._on_estop, ESTOP_QOS)
        self._estop_srv = self.create_service(Trigger, "~/reset_estop", self._on_reset_estop)
        self._estop_msg = Bool()

    # --- lifecycle ----------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Parameters read (and checked), the law built and warmed up, topics and timers opened."""
        try:
            values = {name: self.get_parameter(name).value for name in self._names}
            self._check_values(values)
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
            self.configure_error = " ".join(str(err).split())
            return TransitionCallbackReturn.FAILURE
        self._configured = True
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Commands flow: the law starts from a reset state, the watchdog from ``init`` (the safe command
        until the four inputs are good, then the law engages)."""
        with self._lock:
            self._law.reset()
            self._watchdog = Watchdog(self._watchdog.config)
            self._envelope = Envelope(self._joint_limits, self._envelope.config, u_max=self._u_max)
            self._answered_ns = -1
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
        self._law, self._u_max = build_law(
            self._kind, self._preset, p["controller_overrides"], self.period, self._design_from
        )
        self._watchdog = Watchdog(self._watchdog_config(p.__getitem__))
        self._plausibility = Plausibility(self._plausibility_config)
        self._implausible = ""
        self._envelope = Envelope(self._joint_limits, self._envelope_config, u_max=self._u_max)
        self._max_lead: float = p["max_stamp_lead_s"]
        self._max_age: float = p["max_stamp_age_s"]
        self._log_path: str = p["log_path"]
        # cycle_input: the stamp window of the period being handed over (None: read the clock per message).
        self._period_window: conv.StampWindow | None = None
        self._align_reference: bool = p["align_reference"]

        self._piston: conv.PistonSample | None = None
        self._pressure: conv.PressureSample | None = None
        self._spool: conv.SpoolSample | None = None
        self._reference: ReferenceSample | None = None
        # Lockstep: references by stamp [ns], the newest few (they may arrive before their step).
        self._references: dict[int, ReferenceSample] = {}
        self._invalid: dict[str, conv.Rejection] = {}
        # Steady-clock arrival time [s] of each input's newest accepted message (0: none yet).
        self._arrival = dict.fromkeys(_INPUTS, 0.0)
        self._stamp_offset = math.nan
        self._rejections = RejectionCounter()
        self.stats = diag.LoopStats(self.period, deadlines=self.mode == "realtime")

        self._last_command_ns = -1
        self._last_command = None
        # Flat doubles, LOG_COLUMNS per tick: not GC-tracked, so a long run's log does not make the
        # collector's full passes (which scan every tuple of a list of rows) ever longer.
        self._log = array("d")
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
        # In the container's cycle the inputs come from the loop (cycle_input), not from DDS; with a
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
        self._answered_ns = -1
        self._last_sensor_step = 0.0
        self._timer_steps = 0
        self._sensor_arrivals = 0
        if self.mode == "realtime" and self.timing == "sensor" and not cycle:
            entities.append(self.create_timer(self.period, self._sensor_watchdog, clock=clock))
        self._entities = entities
        self.add_on_set_parameters_callback(self._on_set_parameters)
        latency = int(p["cpu_latency_us"]) if self.mode == "realtime" else -1
        notes = apply_process_tuning(p["gc_mode"], p["fifo_priority"], latency)
        if affinity := set_cpu_affinity(p["cpus"]):
            notes.append(affinity)
        self.get_logger().info(
            f"mode={self.mode} timing={self.timing} law={self._kind}/{self._preset} "
            f"rate={1.0 / self.period:g} Hz stale_timeout={self._watchdog.config.stale_timeout_s:g} s "
            + (", ".join(notes) if notes else "")
        )

    # --- parameters ---------------------------------------------------------------------------

    @staticmethod
    def parameter_specs() -> ParamSpecs:
        """The parameters the node declares besides ``limits.*`` (:func:`declared_specs` has all):
        name -> (default, descriptor); eh-bringup checks a run's values against them before start."""
        return {
            **node_specs(),
            "controller_kind": ("bcsm-hinf", descriptor("controller type", choices=CONTROLLER_KINDS)),
            "controller_preset": (
                "",
                descriptor("preset of the type (YAML in eh_controller/config; empty: default)"),
            ),
            "controller_overrides": (
                "",
                descriptor("YAML mapping of dotted config paths over the preset, e.g. '{u_max: 0.008}'"),
            ),
            "design_from": (
                "",
                descriptor(
                    "plant YAML (eh-bag identify --out) whose model the design uses (empty: the preset's)",
                    read_only=True,
                ),
            ),
            "control_rate_hz": (
                topics.CONTROL_RATE_HZ,
                descriptor("control rate [Hz]", low=10.0, high=10000.0, read_only=True),
            ),
            "stale_timeout_s": (
                0.01,
                descriptor("watchdog: a sample older than this is stale [s]", low=1e-4, high=1.0),
            ),
            "reference_timeout_s": (
                0.05,
                descriptor(
                    "watchdog: the reference is not a safety input; its newest sample is moved along its "
                    "derivatives for up to this long before the safe command [s]",
                    low=1e-4,
                    high=1.0,
                ),
            ),
            "recovery_ticks": (
                20,
                descriptor(
                    "watchdog: good ticks before re-engaging after a fault", low=0, high=100000, integer=True
                ),
            ),
            "reset_after_s": (
                0.2,
                descriptor(
                    "watchdog: a fault longer than this resets the law after recovery_ticks; "
                    "a shorter one resumes at once with the integrators held [s]",
                    low=0.0,
                    high=10.0,
                ),
            ),
            "max_stamp_lead_s": (
                60.0,
                descriptor(
                    "realtime: reject samples stamped further ahead of the local ROS time than this: "
                    "absurd stamps only; staleness goes by arrival time [s]",
                    low=0.0,
                    high=1e6,
                ),
            ),
            "max_stamp_age_s": (
                60.0,
                descriptor(
                    "realtime: reject samples stamped further behind the local ROS time than this: "
                    "absurd stamps only; staleness goes by arrival time [s]",
                    low=1e-3,
                    high=1e6,
                ),
            ),
            "diagnostics_period_s": (
                0.1,
                descriptor("period of /diagnostics [s]", low=0.01, high=10.0, read_only=True),
            ),
            "align_reference": (
                True,
                descriptor(
                    "realtime: evaluate the newest reference at the measurement's stamp (Taylor series of "
                    "its derivatives) instead of using it as sampled; the two streams tick independently"
                ),
            ),
            "stale_recheck": (
                True,
                descriptor(
                    "realtime: confirm a sample that just turned stale at the next check (at most a period "
                    "later, the last command held) before the safe command; fresh samples queued behind "
                    "the tick after this process was held up are handled first"
                ),
            ),
            "own_stall_after_s": (
                0.0,
                descriptor(
                    "realtime: a gap between this controller's own ticks longer than this [s] is not counted "
                    "in the sensors' age (a machine stall that held up the controller and its sensors "
                    "together is not a sensor fault); 0: off",
                    low=0.0,
                    high=1.0,
                ),
            ),
            "log_path": ("", descriptor("CSV of every tick written at exit (empty: none)", read_only=True)),
            "views": (
                True,
                descriptor(
                    "publish the decimated views view/tracking, view/valve, view/pressure (100 Hz "
                    "min/max/last) and view/state, view/loop (10 Hz) for live watching (eh-live)",
                    read_only=True,
                ),
            ),
            "robot_description": (
                "",
                descriptor(
                    "URDF of the rig (the piston joint's limit and safety_controller); empty: the "
                    "robot_description topic when it comes, joint_limits.* until then",
                    read_only=True,
                ),
            ),
            "timing": (
                "timer",
                descriptor(
                    "realtime tick source: timer (rclpy timer), loop (own deadline loop), sensor (a step "
                    "on each complete new sensor sample, the timer filling in when they stop)",
                    choices=TIMINGS,
                    read_only=True,
                ),
            ),
            "busy_tail_s": (
                2e-4,
                descriptor(
                    "timing loop: busy-wait this long before each deadline [s]",
                    low=0.0,
                    high=9e-4,
                    read_only=True,
                ),
            ),
            "poll_period_s": (
                1e-4,
                descriptor(
                    "timing loop: between deadlines, sleep this long between non-blocking executor polls "
                    "instead of blocking in the executor, whose timeout overshoots by 0.4-1 ms in 0.5-1.7 % "
                    "of its calls (0: block in the executor) [s]",
                    low=0.0,
                    high=5e-4,
                    read_only=True,
                ),
            ),
            "gc_mode": ("freeze", descriptor("Python GC during the run", choices=GC_MODES, read_only=True)),
            "fifo_priority": (
                0,
                descriptor(
                    "SCHED_FIFO priority if permitted (0: off)", low=0, high=99, integer=True, read_only=True
                ),
            ),
            **cpu_latency_specs(),
        }

    def _declare(self) -> dict[str, Any]:
        specs = self.parameter_specs()
        values = {name: self.declare_parameter(name, d, desc).value for name, (d, desc) in specs.items()}
        self._limits = declare_dataclass(self, "limits.", conv.SensorLimits())
        self._plausibility_config = declare_dataclass(self, "plausibility.", PlausibilityConfig())
        self._joint_limits_param = declare_dataclass(self, "joint_limits.", JointLimits(), read_only=True)
        self._envelope_config = declare_dataclass(self, "envelope.", EnvelopeConfig(), read_only=True)
        self._check_values(values)
        return values

    @staticmethod
    def _check_values(values: dict[str, Any]) -> None:
        """ParameterError for values the node refuses (at construction and at configure; eh-bringup
        before start): the declared choices, the law's configuration (kind, preset, overrides,
        design_from: its synthesis only runs at configure), the values' relations."""
        check_declared(ControllerNode.parameter_specs(), values)
        check_node_values(values)
        check_law_config(
            values["controller_kind"],
            values["controller_preset"],
            values["controller_overrides"],
            values["design_from"],
        )
        for name, choices in (("timing", TIMINGS), ("executor", EXECUTORS), ("gc_mode", GC_MODES)):
            if values[name] not in choices:
                raise ParameterError(f"{name}: {values[name]!r} is not one of {', '.join(choices)}")
        if values["busy_tail_s"] * values["control_rate_hz"] >= 0.9:
            raise ParameterError("busy_tail_s: must be below 0.9 control periods")
        if values["stale_timeout_s"] >= values["max_stamp_age_s"]:
            raise ParameterError("stale_timeout_s: must be below max_stamp_age_s")

    def _watchdog_config(self, value: Callable[[str], Any]) -> WatchdogConfig:
        """The watchdog's settings from the parameters as ``value(name)`` gives them."""
        realtime = self.mode == "realtime"
        return WatchdogConfig(
            stale_timeout_s=float(value("stale_timeout_s")),
            recovery_ticks=int(value("recovery_ticks")),
            reset_after_s=float(value("reset_after_s")),
            # The recheck is for samples queued behind a held-up process; lockstep has no such wait.
            stale_recheck=bool(value("stale_recheck")) and realtime,
            # Lockstep's samples are stamped in sim time, which stalls with the loop: nothing to discount.
            own_stall_after_s=float(value("own_stall_after_s")) if realtime else 0.0,
            reference_timeout_s=float(value("reference_timeout_s")),
        )

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a run-time change as a whole; apply it only if every part is accepted."""
        changes = {param.name: param.value for param in params}
        try:
            limits = dataclass_from_parameters(conv.SensorLimits, "limits.", self._limits, changes)
            plausibility = dataclass_from_parameters(
                PlausibilityConfig, "plausibility.", self._plausibility_config, changes
            )
            watchdog = self._watchdog_config(lambda name: changes.get(name, self.get_parameter(name).value))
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
                self._plausibility.reconfigure(plausibility)
            # The watchdog keeps its state (a fault or a recovery in progress goes on under the new settings).
            self._watchdog.reconfigure(watchdog)
            self._max_age = age
            self._max_lead = float(changes.get("max_stamp_lead_s", self._max_lead))
            self._align_reference = bool(changes.get("align_reference", self._align_reference))
            if law is not None:
                # A new law starts from a reset state; the next tick uses it.
                self._law, self._u_max, self._kind, self._preset = law
                self._law.reset()
                self.get_logger().info(f"controller switched to {self._kind}/{self._preset}")
        return SetParametersResult(successful=True)

    # --- inputs -------------------------------------------------------------------------------

    def _window(self) -> conv.StampWindow | None:
        # In lockstep the sim time is whatever the simulator says; only real time has a clock to check.
        if self.mode == "lockstep":
            return None
        if self._period_window is not None:
            return self._period_window
        return conv.StampWindow(ros_now(self), self._max_age, self._max_lead)

    def _accept(self, topic: str, parsed: Any) -> bool:
        self.inputs_handled += 1
        if isinstance(parsed, conv.Rejection):
            self._rejections.add(topic, parsed)
            self._invalid[topic] = parsed
            self.get_logger().warning(f"{topic} rejected: {parsed}", throttle_duration_sec=1.0)
            return False
        self._invalid.pop(topic, None)
        self._arrival[topic] = steady_now()
        if topic != "reference":
            self._sensor_arrivals += 1
        return True

    def _on_piston(self, raw: bytes) -> None:
        window = self._window()
        parsed = conv.parse_piston(raw, self._limits, window)
        if self._accept("joint_states", parsed):
            assert isinstance(parsed, conv.PistonSample)
            self._piston = parsed
            u = self._last_command.u if self._last_command is not None else SAFE_COMMAND
            self._implausible = self._plausibility.observe(parsed.stamp, parsed.position, u)
            if window is not None:
                self._stamp_offset = parsed.stamp - window.now
            if self._reference_source is not None:
                reference = self._reference_source(parsed.stamp, raw)
                if reference is not None:
                    self._on_reference(reference)
            self._try_step(repeat_of=_stamp_ns(parsed.stamp))

    def _on_pressure(self, raw: bytes) -> None:
        parsed = conv.parse_load_pressure(raw, self._limits, self._window())
        if self._accept("load_pressure", parsed):
            assert isinstance(parsed, conv.PressureSample)
            self._pressure = parsed
            self._try_step()

    def _on_spool(self, raw: bytes) -> None:
        parsed = conv.parse_spool(raw, self._limits, self._window())
        if self._accept("spool", parsed):
            assert isinstance(parsed, conv.SpoolSample)
            self._spool = parsed
            self._try_step()

    def _on_reference(self, raw: bytes) -> None:
        parsed = conv.parse_reference(raw, self._limits, self._window())
        if self._accept("reference", parsed):
            assert isinstance(parsed, ReferenceSample)
            if self.mode == "lockstep":
                self._references[_stamp_ns(parsed.stamp)] = parsed
                while len(self._references) > _REFERENCE_BUFFER:
                    del self._references[next(iter(self._references))]
            else:
                self._reference = parsed
            self._try_step()

    def _complete_stamp(self) -> int | None:
        """The stamp [ns] of the piston, pressure and spool samples when all three share it, else None."""
        if self._piston is None or self._pressure is None or self._spool is None:
            return None
        t_ns = _stamp_ns(self._piston.stamp)
        same = _stamp_ns(self._pressure.stamp) == t_ns and _stamp_ns(self._spool.stamp) == t_ns
        return t_ns if same else None

    def _try_step(self, repeat_of: int | None = None) -> None:
        """After an input: the event-driven step of lockstep or of ``timing: sensor``, if it is due."""
        if self.mode == "lockstep":
            self._lockstep_try(repeat_of)
        elif self.timing == "sensor" or self._cycle:
            self._sensor_try()

    def cycle_input(self, reference: Any, piston: Any, pressure: Any, spool: Any) -> None:
        """The container's period: the reference and the three sensor messages of one sample, handed
        over directly in that order (the same parsers and checks as from DDS); the step runs on the
        last of them and its command goes to :attr:`command_sink`."""
        # One ROS time for the stamp checks of the period's four messages (they were taken within tens
        # of microseconds; reading the clock for each cost about 20 us a period in real time).
        self._period_window = self._window()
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

    def _lockstep_try(self, repeat_of: int | None) -> None:
        if repeat_of is not None and repeat_of == self._last_command_ns and self._last_command is not None:
            self._pub_cmd.publish(conv.command_msg(self._last_command))
            return
        t_ns = self._complete_stamp()
        if t_ns is not None and t_ns > self._last_command_ns and t_ns in self._references:
            assert self._piston is not None
            self._reference = self._references[t_ns]
            self.control_step(self._piston.stamp)

    def _sensor_try(self) -> None:
        """Real time, timing sensor: one step as soon as the three samples of a new stamp are in.

        The command then answers the newest sample within the round trip through this node (a
        plant that applies commands at its next period gets it before that period far more often
        than from a free-running tick, whose phase to the sensor stream is left to chance).
        """
        t_ns = self._complete_stamp()
        # Answered already, or older (out of order); a stamp more than _MAX_ALIGN_S back is a step
        # of the driver's clock, and answered.
        if t_ns is None or self._answered_ns - _MAX_ALIGN_NS < t_ns <= self._answered_ns:
            return
        self._answered_ns = t_ns
        self._last_sensor_step = steady_now()
        self._sensor_arrivals = 0
        self.control_step(steady_now())

    def _sensor_watchdog(self) -> None:
        """timing sensor: the 1 kHz timer steps (watchdog included) only when the sensors fell silent."""
        if steady_now() - self._last_sensor_step <= 1.5 * self.period:
            return
        now = steady_now()
        self._timer_steps += 1
        if self._state is State.RUNNING and self._sensor_arrivals >= 3 and not self._check(now):
            # Sensor messages keep coming but never three with one stamp: a driver stamping its
            # topics differently (a driver slower than the control rate does not land here).
            self.get_logger().warning(
                "no new sample with one stamp on joint_states, load_pressure and spool for 1.5 periods; "
                "stepping on the timer (a driver must stamp all three with the sampling time)",
                throttle_duration_sec=5.0,
            )
        self.control_step(now)

    # --- e-stop -------------------------------------------------------------------------------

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
            self._envelope.reconfigure(limits, self._envelope.config)
        self.get_logger().info(
            f"limits from the robot_description topic: stroke [{limits.lower:g}, {limits.upper:g}] m, soft "
            f"[{limits.soft_lower:g}, {limits.soft_upper:g}] m, velocity {limits.velocity:g} m/s"
        )

    # --- the control step ---------------------------------------------------------------------

    def realtime_tick(self) -> None:
        """One real-time tick on the steady clock."""
        self.control_step(steady_now())

    def _stamps(self) -> dict[str, float | None]:
        """What the watchdog checks (None: no sample yet): in lockstep each input's newest stamp [s]
        (sim time); in real time its arrival time on the steady clock [s], immune to clock steps."""
        piston, pressure, spool, reference = self._piston, self._pressure, self._spool, self._reference
        if self.mode == "lockstep":
            return {
                "joint_states": None if piston is None else piston.stamp,
                "load_pressure": None if pressure is None else pressure.stamp,
                "spool": None if spool is None else spool.stamp,
                "reference": None if reference is None else reference.stamp,
            }
        arrival = self._arrival
        return {
            "joint_states": None if piston is None else arrival["joint_states"],
            "load_pressure": None if pressure is None else arrival["load_pressure"],
            "spool": None if spool is None else arrival["spool"],
            "reference": None if reference is None else arrival["reference"],
        }

    def _check(self, now: float) -> str:
        """Why the data cannot be used at ``now`` (empty string: it can); the watchdog's check."""
        return self._watchdog.check(now, self._stamps(), self._invalid)

    @property
    def _state(self) -> State:
        """The watchdog's state (init, running, fault)."""
        return self._watchdog.state

    def _log_event(self, event: Event | None, note: str) -> None:
        """Log a transition the watchdog reported (faults as errors, at most once a second)."""
        if event is Event.FAULT:
            self.get_logger().error(note, throttle_duration_sec=1.0)
        elif event is Event.RESUMED:
            self.get_logger().info(note, throttle_duration_sec=1.0)
        elif event is Event.RESET:
            self.get_logger().info(note)

    def control_step(self, now: float) -> None:
        """Compute and publish the command for ``now`` [s] (sim time in lockstep, steady time in real
        time); never raises on data. Only while active; an error in the step publishes the safe
        command instead (and is logged)."""
        with self._lock:
            if not self._active:
                return
            try:
                self._control_step(now)
            except Exception as err:
                self.get_logger().error(
                    f"control step failed ({err!r}): safe command", throttle_duration_sec=1.0
                )
                self._law.hold()
                self._publish_safe()

    def _publish_safe(self) -> None:
        """The safe command (u = 0, spool centred), once; the caller holds the lock. Stamped with the
        ROS time in real time, with the last command's stamp (sim time) in lockstep."""
        if self._pub_cmd is None:
            return
        if self.mode == "realtime":
            stamp = ros_now(self)
        else:
            stamp = self._last_command.stamp if self._last_command is not None else 0.0
        command = Command(stamp, SAFE_COMMAND)
        self._pub_cmd.publish(conv.command_msg(command, self._command_msg))
        if self.command_sink is not None:
            self.command_sink(command)
        self._last_command = command

    def _control_step(self, now: float) -> None:
        start = time.perf_counter()
        invalid: Mapping[str, object] = self._invalid
        if self._implausible:
            # A plausibility fault is the sensor's: the watchdog treats it as an invalid joint_states.
            invalid = {"joint_states": self._implausible, **invalid}
        decision = self._watchdog.tick(now, self._stamps(), invalid)
        if self._estop.latched:
            # E-stop: the safe command every period, the law held (the watchdog still judges the data).
            decision = Decision(Action.SAFE, "e-stop", hold=True, data_good=decision.data_good)
        elif decision.action is Action.STEP and self._estop.take_reset():
            decision = Decision(Action.STEP, reset=True, data_good=True, note="e-stop reset: law reset")
        if decision.action is Action.DEFER:
            # Nothing published: the plant holds the last command until the next check.
            self.stats.tick(start, time.perf_counter() - start)
            if self._log_path:
                held = self._last_command.u if self._last_command is not None else SAFE_COMMAND
                self._log_row(now, held, False, None, self._reference)
            return
        measurement: Measurement | None = None
        reference = self._reference
        law_input: tuple[Measurement, ReferenceSample] | None = None
        u, ok = SAFE_COMMAND, False
        if decision.data_good:
            assert self._piston is not None
            assert self._pressure is not None
            assert self._spool is not None
            assert self._reference is not None
            measurement = conv.combine_measurement(self._piston, self._pressure, self._spool)
            # The law's z1 = x1 - r (11) needs r at the instant x1 was measured; in real time the
            # reference ticks on its own, so its newest sample is shifted there. The log always holds
            # the shifted r, so its error is the tracking error whichever the law used.
            reference = self._reference
            if self.mode != "lockstep" and abs(self._piston.stamp - reference.stamp) <= _MAX_ALIGN_S:
                reference = reference.at(self._piston.stamp)
            law_input = (measurement, reference if self._align_reference else self._reference)
        if decision.action is Action.STEP:
            assert law_input is not None
            if decision.reset:
                self._law.reset()
            self._log_event(decision.event, decision.note)
            limit = self._envelope.step(law_input[0], law_input[1], self.period)
            if limit.event:
                self.get_logger().warning(limit.event, throttle_duration_sec=1.0)
                self._next_diagnostics = 0.0  # the state change on /diagnostics at once
            if limit.reference is None:
                # LIMIT: the envelope's braking command; the law's integrators held meanwhile.
                self._law.hold()
                decision = self._watchdog.law_result(now, True, "")
                u, ok = limit.u, True
            else:
                if limit.reset:
                    self._law.reset()
                out = self._law.step(law_input[0], limit.reference)
                good = out.ok and math.isfinite(out.u)
                decision = self._watchdog.law_result(now, good, out.reason)
                if good:
                    u, ok = out.u, True
        if decision.action is Action.SAFE:
            self._log_event(decision.event, decision.note)
            if decision.hold:
                self._law.hold()
        if self.mode == "lockstep":
            stamp = now
        else:
            # The command answers its measurement (ROS time); without one it is stamped now.
            stamp = ros_now(self) if measurement is None else measurement.stamp
        command = Command(stamp, u)
        self._pub_cmd.publish(conv.command_msg(command, self._command_msg))
        if self.command_sink is not None:
            self.command_sink(command)
        if self._views is not None and measurement is not None:
            assert reference is not None
            self._views.step(
                measurement.stamp,
                reference.r,
                measurement.piston_position,
                u,
                measurement.spool_position,
                measurement.load_pressure,
            )
        done = time.perf_counter()
        self._last_command = command
        self._last_command_ns = _stamp_ns(now)
        self.stats.tick(start, done - start)
        newest = self._newest_arrival()
        if ok and newest > 0.0:
            self.stats.latency(steady_now() - newest)
        if self._log_path:
            self._log_row(now, u, ok, measurement, reference)

    def _newest_arrival(self) -> float:
        """Steady time [s] the newest sensor message arrived (0.0: none yet)."""
        return max(self._arrival["joint_states"], self._arrival["load_pressure"], self._arrival["spool"])

    def _log_row(
        self,
        now: float,
        u: float,
        ok: bool,
        measurement: Measurement | None,
        reference: ReferenceSample | None,
    ) -> None:
        r = reference.r if reference is not None else math.nan
        if measurement is None:
            self._log.extend((now, math.nan, r, math.nan, math.nan, math.nan, math.nan, u, float(ok)))
            return
        m = measurement
        stamp = self._piston.stamp if self._piston is not None else math.nan
        self._log.extend(
            (
                now,
                stamp,
                r,
                m.piston_position,
                m.piston_velocity,
                m.load_pressure,
                m.spool_position,
                u,
                float(ok),
            )
        )

    def send_safe_command(self) -> None:
        """Publish the safe command once (u = 0, spool centred): the last word of a stopping controller,
        so the valve is not left open at the last command until the driver's own timeout."""
        if self.mode != "realtime" or not self._active:
            return  # lockstep: the simulator owns time and stops the plant itself; inactive: sent already
        with self._lock:
            # Stamped now (ROS time): it answers no measurement, and may come long after the last one.
            self._publish_safe()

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
        if not self._log_path:
            return
        path = Path(self._log_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(LOG_COLUMNS)
            width = len(LOG_COLUMNS)
            for start in range(0, len(self._log), width):
                row = self._log[start : start + width]
                writer.writerow([repr(v) for v in row[:-1]] + [int(row[-1])])

    # --- diagnostics --------------------------------------------------------------------------

    def after_tick(self) -> None:
        """Deadline loop: the /diagnostics report when due, in the slack right after a tick."""
        now = time.monotonic()
        if now >= self._next_diagnostics:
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
        watchdog = self._watchdog
        estop = self._estop
        if estop.latched:
            level = diag.ERROR
            message = (
                "e-stop: engaged"
                if estop.state == "engaged"
                else "e-stop: latched (released on the panel), waiting for ~/reset_estop"
            )
        elif watchdog.state is State.FAULT:
            level, message = diag.ERROR, f"safe command: {watchdog.reason}"
        elif watchdog.state is State.INIT:
            level, message = diag.WARN, f"safe command: {watchdog.reason}"
        elif self._envelope.state is EnvelopeState.LIMIT:
            level, message = diag.WARN, f"LIMIT: {self._envelope.reason}"
        elif recent:
            level, message = diag.WARN, f"{recent} rejected messages"
        else:
            level, message = diag.OK, "tracking"
        values: dict[str, object] = {
            diag.KEY_MODE: self.mode,
            "controller": f"{self._kind}/{self._preset}",
            "u_max": self._u_max,
            diag.KEY_FAULT: watchdog.reason,
            "faults_total": watchdog.faults_total,
            diag.KEY_SAFE_TICKS_TOTAL: watchdog.safe_ticks,
            diag.KEY_ESTOP: str(estop.state),
            diag.KEY_ESTOP_ENGAGED_TOTAL: estop.engagements,
            diag.KEY_ESTOP_RESETS_TOTAL: estop.resets,
            diag.KEY_PLAUSIBILITY_JUMPS_TOTAL: self._plausibility.jumps,
            diag.KEY_PLAUSIBILITY_FROZEN_TOTAL: self._plausibility.frozen_total,
            **(
                {
                    diag.KEY_STALE_RECHECKS_TOTAL: watchdog.stale_rechecks,
                    diag.KEY_STALE_CLEARED_TOTAL: watchdog.stale_cleared,
                    "own_stall_total_s": watchdog.own_stall_total_s,
                }
                if self.mode == "realtime"
                else {}
            ),
            **({diag.KEY_TIMER_STEPS_TOTAL: self._timer_steps} if self.timing == "sensor" else {}),
            **(
                {
                    KEY_STAMP_OFFSET: self._stamp_offset,
                    diag.KEY_FAULT_SINCE: watchdog.fault_since if watchdog.faults_total else -1.0,
                    diag.KEY_LAST_SAMPLE: self._newest_arrival() or -1.0,
                }
                if self.mode == "realtime"
                else {}
            ),
            **self.stats.window(),
            **rejected,
            **self._envelope.diagnostics(self._limits_source),
        }
        status = diag.make_status(
            diag.status_name(self.get_name(), diag.CONTROLLER_TASK), level, message, values
        )
        # The report's time: system time, or in lockstep the sim time of /clock (use_sim_time).
        now = ros_now(self)
        self._pub_diag.publish(diag.make_array(now, [status]))
        if self._views is not None:
            self._views.publish_state(now, level, message, self.view_states(), values)

    def view_states(self, lifecycle: str = "") -> dict[str, object]:
        """The loop's states for view/state (eh_msgs_py.views.STATE_KEYS): lifecycle, watchdog, fault, the
        e-stop latch (clear, engaged, latched) and the envelope (tracking, limit, off). A state added to
        the node is one more key here, and one more series in the layout's State Transitions panel."""
        return {
            "lifecycle": lifecycle or ("active" if self._active else "inactive"),
            "watchdog": str(self._watchdog.state),
            # The watchdog keeps its last reason after recovering: shown while it holds the safe command.
            "fault": self._watchdog.reason if self._watchdog.state is not State.RUNNING else "",
            "estop": str(self._estop.state),
            "envelope": self._envelope.shown_state,
        }

    def _publish_view_state(self, lifecycle: str = "") -> None:
        """view/state at once (a lifecycle transition), not waiting for the next report."""
        if self._views is None:
            return
        states = self.view_states(lifecycle)
        running = states["lifecycle"] == "active" and self._watchdog.state is State.RUNNING
        level = diag.OK if running else diag.WARN
        self._views.publish_state(ros_now(self), level, str(states["lifecycle"]), states)

    # --- interfaces (shim; the controller rewrite replaces this) ---

    def update(
        self,
        reference: JointState | None,
        piston: JointState,
        pressure: FluidPressure | None,
        spool: JointState,
    ) -> Command | None:
        """CycleController.update: :meth:`cycle_input`; the command published in this call (None: none)."""
        published: list[Command] = []
        sink, self.command_sink = self.command_sink, published.append
        try:
            self.cycle_input(reference, piston, pressure, spool)
        finally:
            self.command_sink = sink
        return published[-1] if published else None

    @property
    def failed(self) -> bool:
        """HostedNode.failed: the controller never ends a run by itself."""
        return False

    def final_report(self, wait_for_listener_s: float) -> None:
        """HostedNode.final_report (eh_msgs_py.hosted.send_final_report)."""
        from eh_msgs_py.hosted import send_final_report  # noqa: PLC0415 (shim)

        send_final_report(
            (self._pub_diag, self.publish_diagnostics) if self._configured else None, wait_for_listener_s
        )

    def finish(self) -> None:
        """HostedNode.finish: the per-tick log."""
        self.write_log()

    def take_clock(self) -> rclpy.clock.Clock | None:
        """HostedNode.take_clock (eh_msgs_py.hosted.release_clock)."""
        from eh_msgs_py.hosted import release_clock  # noqa: PLC0415 (shim)

        return release_clock(self._time_source, self.get_clock())


def run_deadline_loop(node: ControllerNode, executor: Executor, busy_tail: float, poll: float = 0.0) -> None:
    """Tick ``node`` on absolute steady-clock deadlines, doing executor work in between.

    Until ``busy_tail`` [s] before the deadline the executor handles incoming
    messages: with ``poll`` > 0 by non-blocking ``spin_once(0)`` calls with
    ``time.sleep(poll)`` between them, else blocking in ``spin_once`` with a
    timeout. The blocking wait is cheaper, but its timeout overshoots (p50
    15-66 us, p99 0.3-0.5 ms, and beyond 0.4 ms in 0.5-1.7 % of the calls
    with a 1 kHz subscription, SCHED_FIFO or not: it sometimes returns only
    with the next message), which makes a tick late; sleeping 0.1 ms and
    polling returned within 58 us of its target in 99.9 % of the steps. The
    tail is a busy wait, which absorbs the wake-up latency of the OS. Right
    after the tick comes the /diagnostics report when due
    (:meth:`ControllerNode.after_tick`): as a timer callback its 0.4 ms landed
    on about 1 % of the deadlines. A deadline missed by more than a period is
    skipped, not caught up (a burst of late commands is worse than one
    missing one).
    """
    period_ns = round(node.period * 1e9)
    tail_ns = round(busy_tail * 1e9)
    poll_ns = round(poll * 1e9)
    deadline = time.monotonic_ns() + period_ns
    executor.add_node(node)
    try:
        while rclpy.utilities.ok() and not SHUTDOWN.is_set():
            now = time.monotonic_ns()
            while now < deadline - tail_ns:
                if poll_ns:
                    # spin_once(0) takes at most one event: poll again at once while inputs come in.
                    handled = node.inputs_handled
                    executor.spin_once(timeout_sec=0.0)
                    now = time.monotonic_ns()
                    if node.inputs_handled == handled and now < deadline - tail_ns:
                        time.sleep(min(poll_ns, deadline - tail_ns - now) * 1e-9)
                else:
                    executor.spin_once(timeout_sec=(deadline - tail_ns - now) * 1e-9)
                now = time.monotonic_ns()
            while now < deadline:
                now = time.monotonic_ns()
            node.realtime_tick()
            node.after_tick()
            deadline += period_ns
            if now - deadline > period_ns:
                node.stats.restart_period()
                deadline = now + period_ns
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # The EventsExecutor raises a bare RuntimeError when SIGINT shut the context down mid-wait.
        if rclpy.utilities.ok():
            raise
    finally:
        executor.remove_node(node)


def declared_specs() -> ParamSpecs:
    """Every parameter the controller declares (the dataclass groups too, as ``_declare`` declares them:
    ``limits.*``, ``plausibility.*``, ``joint_limits.*``, ``envelope.*``): name -> (default, descriptor)."""
    return {
        **ControllerNode.parameter_specs(),
        **dataclass_specs("limits.", conv.SensorLimits()),
        **dataclass_specs("plausibility.", PlausibilityConfig()),
        **dataclass_specs("joint_limits.", JointLimits(), read_only=True),
        **dataclass_specs("envelope.", EnvelopeConfig(), read_only=True),
    }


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
