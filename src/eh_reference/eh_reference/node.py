"""rclpy node of the reference generator: publishes r and its four derivatives at the control rate.

Publishes ``reference`` (JointState, names r, r_d1..r_d4) and /diagnostics;
subscribes to ``joint_states`` for the piston position the reference
engages from, and in lockstep mode to ``/clock``.

- Engagement: the reference starts at the actuator's position (the first
  valid ``joint_states`` sample) and blends smoothly into the profile
  (:func:`eh_reference.core.make_reference`, ``blend_time`` of the config).
  Nothing is published before that.
- Re-engagement (real time): when the piston stream stops for longer than
  ``reengage_after_s`` and then resumes (a driver restarted, a cable
  re-plugged), the reference engages again from the current position, so
  the controller resumes with a small error instead of a jump.
- ``lockstep``: for every /clock t_k the samples ref(t_k) ..
  ref(t_k + L/rate_hz) that were not sent yet, L = ``lookahead_steps``
  (a repeated /clock gets them all again: the generator is a function of t).
  With L = 1 the sample for the next step is already at the controller when
  the simulator publishes that step, so the reference is off the loop's
  critical path (simulator -> controller -> simulator: two DDS hops per step
  instead of three). The controller picks the sample by stamp; if
  ``rate_hz`` differs from the simulator's rate, the look-ahead samples are
  just not used and ref(t_k) still answers t_k. The first
  sample goes out only when ``reference`` has ``min_subscribers`` matched
  subscriptions (the bringup counts the recorder in) plus ``settle_s``; until
  then the newest /clock is held (the simulator re-sends it). Once engaged
  the node stops listening to ``joint_states`` (lockstep never re-engages).
  After
  ``startup_timeout_s`` the node gives up with an error (exit status 1).
- ``realtime``: a 1 kHz steady-clock timer samples ref(now), ``now`` and the
  stamp being the node's ROS time (the system clock).
- ``cycle`` (constructor argument, set by the container ``eh_bringup.container``
  when the simulator and the controller run in the same process): no
  subscription and no timer; the container's loop calls
  :meth:`ReferenceNode.sample` once per period with the piston sample, which
  publishes ref(t_k) and returns it (engagement as above).

Before the node is destroyed (SIGINT) it waits up to ``flush_timeout_s``
for the reliable subscribers (the recorder) to acknowledge the last samples.

Lifecycle (a managed node, ``~/change_state``): built at construction;
active: publishing (a real-time reference reactivated engages again from
the current position); inactive: nothing published. The console script
activates at once unless ``autostart`` is false; the container before its
cycle.

No mathematics here: the generator is :mod:`eh_reference.core`.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from eh_msgs_py import conversions as conv
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.config import config_file
from eh_msgs_py.hosted import DiagnosticsChannel, HostedNodeMixin
from eh_msgs_py.params import ParameterError, load_yaml, replace
from eh_msgs_py.qos import CLOCK_QOS, CONTROL_QOS, DIAGNOSTICS_QOS, sensor_subscription_qos
from eh_msgs_py.runtime.clocks import ros_now, steady_clock
from eh_msgs_py.runtime.gate import SubscriberGate
from eh_msgs_py.runtime.scheduling import apply_process_tuning, set_cpu_affinity
from eh_msgs_py.runtime.spinning import make_executor, spin_until
from eh_msgs_py.runtime.startup import bring_up, start_node
from eh_msgs_py.validation import (
    ParamSpecs,
    RejectionCounter,
    check_declared,
    check_node_values,
    descriptor,
    lockstep_start_specs,
    node_specs,
    time_mode_of,
)
from eh_reference.core import KINDS, ReferenceConfig, ReferenceGenerator, make_reference


class ReferenceNode(LifecycleNode, HostedNodeMixin):
    """Reference publisher; see the module docstring."""

    def __init__(self, *, cycle: bool = False) -> None:
        super().__init__("reference_node")
        self._cycle = cycle
        self._active = False
        p = self._declare()
        self.mode: str = time_mode_of(self, p["mode"])
        self.autostart: bool = p["autostart"]
        config = self.reference_config(p)
        self._config = config
        self._reengage_after = float(p["reengage_after_s"])
        self._limits = conv.SensorLimits()
        self._rejections = RejectionCounter()
        # Build (and JIT-compile) one generator now, so the first engagement costs no time.
        make_reference(config, 0.0, 0.0).sample(0.0)
        self._generator: ReferenceGenerator | None = None
        self._engagements = 0
        self._published = 0
        self._latest_position: float | None = None
        self._latest_stamp = 0.0
        self._last_piston_wall = -1.0
        self._pending_engage = True
        self._pending_clock: int | None = None
        self._message = JointState()
        self._lookahead = int(p["lookahead_steps"])
        self._period_ns = round(1e9 / float(p["rate_hz"]))
        self._next_cycle_publish_ns = 0
        self._sent_ns: deque[int] = deque(maxlen=self._lookahead + 4)
        self._last_clock_ns = -1
        self.failed = False
        self._flush_timeout = float(p["flush_timeout_s"])

        # Relative names: the namespace is the node's (``__ns``, launch ``namespace``).
        self._pub = self.create_publisher(JointState, topics.REFERENCE.name, CONTROL_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
        # raw=True: the parser decodes the CDR bytes (eh_msgs_py.cdr), far cheaper than a message object.
        self._sub_piston = (
            None
            if cycle
            else self.create_subscription(
                JointState,
                topics.JOINT_STATES.name,
                self._on_piston,
                sensor_subscription_qos(self.mode),
                raw=True,
            )
        )
        clock = steady_clock()
        self.create_timer(p["diagnostics_period_s"], self._publish_diagnostics, clock=clock)
        self._started = self.mode != "lockstep"
        if self.mode == "lockstep":
            if not cycle:
                self.create_subscription(Clock, topics.CLOCK.name, self._on_clock, CLOCK_QOS)
            self._gate = SubscriberGate(
                [(self._pub, int(p["min_subscribers"]))],
                settle_s=float(p["settle_s"]),
                timeout_s=float(p["startup_timeout_s"]),
            )
            self._start_timer = self.create_timer(0.02, self._start_when_matched, clock=clock)
        elif not cycle:
            self.create_timer(1.0 / p["rate_hz"], self._on_timer, clock=clock)
        affinity = set_cpu_affinity(p["cpus"])
        # In its own process (real time) its timer thread under SCHED_FIFO below the loop's: at normal
        # priority a busy host starved it past the controller's watchdog (the processes layout: 10 faults
        # in 5 s on a CI host of 2026-12-21). Hosted in the container, the container sets the priorities.
        tuning = [] if cycle else apply_process_tuning("default", int(p["fifo_priority"]))
        self.get_logger().info(
            f"mode={self.mode} kind={config.kind} blend={config.blend_time:g} s {affinity}"
            + "".join(f", {note}" for note in tuning)
        )

    @staticmethod
    def reference_config(p: dict[str, Any]) -> ReferenceConfig:
        """The profile from the parameters' values ``p`` (file, kind, blend); ParameterError naming
        the parameter (eh-bringup calls it too, before start)."""
        path = p["config_file"] or config_file("eh_reference", "reference.yaml")
        try:
            config = load_yaml(ReferenceConfig, path)
        except ParameterError as err:
            raise ParameterError(f"config_file: {err}") from None
        if p["kind"]:
            config = replace(config, kind=p["kind"])
        if p["blend_time_s"] >= 0.0:
            config = replace(config, blend_time=p["blend_time_s"])
        return config

    @staticmethod
    def parameter_specs() -> ParamSpecs:
        """Every parameter the node declares: name -> (default, descriptor); eh-bringup checks a run's
        values against them before start."""
        specs: ParamSpecs = {
            **node_specs(),
            "config_file": (
                "",
                descriptor("reference YAML (empty: eh_reference/config/reference.yaml)", read_only=True),
            ),
            "kind": (
                "",
                descriptor("profile override (empty: the file's)", choices=("", *KINDS), read_only=True),
            ),
            "blend_time_s": (
                -1.0,
                descriptor("engagement blend override [s] (negative: the file's)", low=-1.0, high=60.0),
            ),
            "rate_hz": (
                topics.CONTROL_RATE_HZ,
                descriptor(
                    "realtime: publication rate; lockstep: step of the look-ahead samples [Hz]",
                    low=1.0,
                    high=10000.0,
                    read_only=True,
                ),
            ),
            "lookahead_steps": (
                1,
                descriptor(
                    "lockstep: also publish the samples of this many next steps (0: answer t_k only)",
                    low=0,
                    high=100,
                    integer=True,
                    read_only=True,
                ),
            ),
            "reengage_after_s": (
                0.2,
                descriptor("realtime: re-engage after a piston data gap longer than this [s]", low=0.001),
            ),
            "diagnostics_period_s": (0.1, descriptor("period of /diagnostics [s]", low=0.01, high=10.0)),
            "fifo_priority": (
                0,
                descriptor(
                    "SCHED_FIFO priority of the executor thread if permitted (0: off; hosted in the "
                    "container: the container's)",
                    low=0,
                    high=99,
                    integer=True,
                    read_only=True,
                ),
            ),
            "min_subscribers": (
                1,
                descriptor(
                    "lockstep: matched subscriptions of reference before the first sample",
                    low=0,
                    high=100,
                    integer=True,
                    read_only=True,
                ),
            ),
        }
        specs.update(lockstep_start_specs())
        return specs

    def _declare(self) -> dict[str, Any]:
        specs = self.parameter_specs()
        values = {name: self.declare_parameter(name, d, desc).value for name, (d, desc) in specs.items()}
        check_declared(specs, values)
        check_node_values(values)
        return values

    def _on_piston(self, raw: bytes | JointState) -> None:
        parsed = conv.parse_piston(raw, self._limits)
        if isinstance(parsed, conv.Rejection):
            self._rejections.add("joint_states", parsed)
            return
        wall = time.monotonic()
        if self._last_piston_wall >= 0.0 and wall - self._last_piston_wall > self._reengage_after:
            self._pending_engage = self.mode == "realtime"
        self._last_piston_wall = wall
        self._latest_position = parsed.position
        self._latest_stamp = parsed.stamp
        if self.mode == "lockstep" and self._generator is None and not self._cycle:
            self._engage(parsed.stamp)
            self._publish_pending()
            # Lockstep never re-engages: one message per step less to take from DDS.
            if self._sub_piston is not None:
                self.destroy_subscription(self._sub_piston)

    def _publish_pending(self) -> None:
        """Lockstep: answer the held /clock once engaged and the subscribers matched."""
        if self._started and self._generator is not None and self._pending_clock is not None:
            self._answer_clock(self._pending_clock)
            self._pending_clock = None

    def _start_when_matched(self) -> None:
        """Lockstep: allow publishing once ``reference`` has its subscribers (+ settle)."""
        if not self._active:
            return
        state = self._gate.poll(self.get_logger())
        if state == SubscriberGate.WAIT:
            return
        self._start_timer.cancel()
        if state == SubscriberGate.TIMED_OUT:
            self.failed = True
            return
        self._started = True
        # Answer a /clock that arrived while waiting.
        self._publish_pending()

    def _engage(self, start_time: float) -> None:
        assert self._latest_position is not None
        self._generator = make_reference(self._config, self._latest_position, start_time)
        self._pending_engage = False
        self._engagements += 1
        self.get_logger().info(
            f"engaged from x1 = {self._latest_position:.6f} m at t = {start_time:.6f} s "
            f"(engagement {self._engagements})"
        )

    def _publish(self, t: float, send: bool = True) -> JointState | None:
        """ref(t) as a message, published unless ``send`` is false (None: before the engagement)."""
        assert self._generator is not None
        if t < self._generator.start_time:
            return None
        msg = conv.reference_msg(self._generator.sample(t), self._message)
        if send:
            self._pub.publish(msg)
            self._published += 1
        return msg

    @property
    def started(self) -> bool:
        """Lockstep: ``reference`` has its subscribers (the first sample may go out); real time: always."""
        return bool(self._started)

    def sample(self, t: float, piston: JointState | bytes) -> JointState | None:
        """The container's period at ``t`` [s]: take the piston sample (engage from it, or re-engage
        after a gap in real time), publish ref(t) and return its message (None: no valid piston
        sample yet; reused by the next call).

        The controller gets ref(t) every period; the topic carries it at ``rate_hz`` (the control
        rate by default; lower, e.g. 100 Hz, only for the recorder and other listeners: in the
        container the controller never reads the topic)."""
        self._on_piston(piston)
        if self._latest_position is None:
            return None
        if self._pending_engage or self._generator is None:
            self._engage(t)
        t_ns = round(t * 1e9)
        due = t_ns >= self._next_cycle_publish_ns
        if due:
            # 0.1 ms early still counts: the samples' stamps are period boundaries, give or take.
            self._next_cycle_publish_ns = t_ns + self._period_ns - 100_000
        return self._publish(t, send=due)

    def _answer_clock(self, t_ns: int) -> None:
        """Lockstep: ref(t_k) .. ref(t_k + L periods), each once; all again for a repeated /clock."""
        repeated = t_ns == self._last_clock_ns
        self._last_clock_ns = t_ns
        for j in range(self._lookahead + 1):
            stamp_ns = t_ns + j * self._period_ns
            if repeated or stamp_ns not in self._sent_ns:
                self._publish(stamp_ns * 1e-9)
                if stamp_ns not in self._sent_ns:
                    self._sent_ns.append(stamp_ns)

    # --- lifecycle ----------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The generator's configuration and topics are built at construction (parameters read then)."""
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publishing; in real time a reactivated reference engages again from the current position."""
        if self.mode == "realtime" and self._generator is not None:
            self._pending_engage = True
        self._active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """No more reference samples."""
        self._active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unconfigured again."""
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """From any state: nothing published any more."""
        self._active = False
        return TransitionCallbackReturn.SUCCESS

    def _on_clock(self, msg: Clock) -> None:
        t_ns = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)
        if self._generator is None or not self._started or not self._active:
            self._pending_clock = t_ns
            return
        self._answer_clock(t_ns)

    def _on_timer(self) -> None:
        if self._latest_position is None or not self._active:
            return
        now = ros_now(self)  # stamps are ROS time (the timer itself runs on the steady clock)
        if self._pending_engage:
            self._engage(now)
        self._publish(now)

    def destroy_node(self) -> None:
        """Wait (bounded) until the reliable subscribers acknowledged the last samples, then destroy."""
        if not self._pub.wait_for_all_acked(Duration(nanoseconds=round(self._flush_timeout * 1e9))):
            self.get_logger().warning(f"{self._pub.topic_name}: last samples not acknowledged in time")
        super().destroy_node()

    def diagnostics_channel(self) -> DiagnosticsChannel:
        """HostedNode.final_report: the report goes out on /diagnostics."""
        return self._pub_diag, self._publish_diagnostics

    def _publish_diagnostics(self) -> None:
        recent, values = self._rejections.window()
        engaged = self._generator is not None
        level = diag.WARN if recent or not engaged else diag.OK
        message = "waiting for the piston position" if not engaged else "publishing"
        if recent:
            message += f"; {recent} rejected messages"
        status_values: dict[str, object] = {
            diag.KEY_MODE: self.mode,
            "kind": self._config.kind,
            "engagements_total": self._engagements,
            "published_total": self._published,
            **values,
            diag.KEY_NODE: self.get_fully_qualified_name(),
        }
        status = diag.make_status(
            diag.status_name(self.get_name(), diag.REFERENCE_TASK), level, message, status_values
        )
        # The report's time: system time, or in lockstep the sim time of /clock (use_sim_time).
        self._pub_diag.publish(diag.make_array(ros_now(self), [status]))


def main(args: list[str] | None = None) -> None:
    """Console script ``reference_node`` (``ros2 run eh_reference reference_node``)."""
    node = start_node(ReferenceNode, "reference_node", args)
    if node.autostart and not bring_up(node):
        node.destroy_node()
        sys.exit(1)
    spin_until(node, make_executor(str(node.get_parameter("executor").value)), lambda: node.failed)
    if node.failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
