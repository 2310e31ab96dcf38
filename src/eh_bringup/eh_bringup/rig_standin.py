"""A stand-in for a rig that runs ros2_control: the simulator's plant core behind ros2_control's topics.

    python -m eh_bringup.rig_standin --duration 10 [--command-type JointState] [--pressure-topic T]
        [--pause-at 3 --pause-for 0.3 --pause-every 2] [--report out.json]

What the loop sees of a ros2_control machine (controller manager, joint_state_broadcaster,
forward_command_controller), with the plant of :mod:`eh_plant_sim.core` as the hardware:

- ``/joint_states`` (sensor_msgs/JointState, reliable, as joint_state_broadcaster publishes with the
  system default QoS) every 1 ms: every joint of the machine in the broadcaster's order, here
  ``boom_swing`` (an extra joint the loop ignores), ``spool``, ``piston``; position, velocity and
  effort for each; the piston's effort is the load force P_L x piston area [N];
- the command, as forward_command_controller takes it (std_msgs/Float64MultiArray on
  ``/valve_controller/commands``, ``data = [u]``) or as a topic-based system does (sensor_msgs/JointState,
  ``--command-field`` of joint ``--command-joint``);
- one thread on absolute 1 ms boundaries of the steady clock, as ros2_control_node's loop: read (the
  sample at the boundary, published), write (the newest command received during the last period,
  applied from this boundary: one period after the sample it answers, at best), then the plant
  integrated over the period. No command for ``--command-timeout`` (0.1 s): the valve is centred.

``--pause-at/--pause-for/--pause-every``: ``/joint_states`` stops for a while (the rig's
broadcaster stalled), counted from the first command received; the delay from the last sample to the
first safe command (u = 0.0) received is measured per pause (steady clock, this process).
``--report FILE``: JSON of the counts, those delays and, for JointState commands (stamped), how many
periods after their sample the commands acted. Per stop also where the time went (all from the last
sample's stamp, the boundary it was taken at, system clock): ``safe_received_ms``, the safe command's
reception by this process's DDS (rmw's received timestamp: without this loop's wait for its next
boundary); ``safe_taken_ms``, its take by this loop at that boundary (``safe_delays_ms`` counts from
the end of the sample's publication instead); ``safe_stamped_ms`` (JointState commands), the
controller's stamp of its safe command (ros_now when it sent it). ``round_trip_ms``: for stamped
commands, from their sample's stamp to their reception here (the path through the adapter and the
law; median, 99th percentile, max).
``--command-log FILE``: every command received, CSV ``t_ns,u`` (t the steady clock, CLOCK_MONOTONIC,
when this loop took it). ``--joint-states-qos best_effort``: /joint_states published best effort (a
relay); reliable by default, as joint_state_broadcaster.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

import rclpy
import rclpy.utilities
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64MultiArray

from eh_msgs_py.cdr import encode_fluid_pressure, encode_joint_state
from eh_msgs_py.qos import CONTROL_QOS, SENSOR_REALTIME_QOS
from eh_msgs_py.ros2_control import COMMAND_FIELDS, COMMAND_TYPES
from eh_msgs_py.runtime.clocks import steady_offset_ns
from eh_msgs_py.runtime.environment import dds_profile_env
from eh_msgs_py.runtime.heap import freeze_heap
from eh_msgs_py.runtime.scheduling import HELPER_PRIORITY_BELOW, fifo_priorities
from eh_msgs_py.runtime.signals import SHUTDOWN, install_shutdown_signals, stop_with_parent
from eh_msgs_py.runtime.spinning import make_executor
from eh_plant_sim.core.parameters import load_simulation_config
from eh_plant_sim.core.plant import SimulationPlant

PROG = "rig_standin"
JOINTS = ("boom_swing", "spool", "piston")
"""The broadcaster's order: not the contract's, with an extra joint."""
PERIOD_NS = 1_000_000
DRAIN_MAX_EVENTS = 16
"""At most this many executor events handled at one boundary."""


def _received_ns(info: Any) -> int:
    """rmw's received timestamp [ns, system clock] of a taken message's info (0: none)."""
    return int(info["received_timestamp"]) if info else 0


class RigStandin(Node):
    """The plant behind ros2_control's topics (module docstring)."""

    def __init__(self, args: argparse.Namespace) -> None:
        super().__init__(PROG)
        self.args = args
        config = load_simulation_config(args.plant_file)
        self.plant = SimulationPlant(config)
        self.plant.step(0.0)  # the numba kernels loaded before the first period
        self.plant.reset()
        self.area = config.plant.piston_area
        self._lock = threading.Lock()
        self.u = 0.0
        self.last_command_ns = 0
        self.commands = 0
        self.published = 0
        self.u_stamp_ns = 0
        self.first_command_ns: int | None = None
        self.command_age: dict[int, int] = {}
        """JointState commands: periods between the sample a command answers (its stamp) and the boundary
        it is applied from, counted per period (1: the next period, the best a read-write cycle does)."""
        self._sample_stamps: dict[int, int] = {}
        self.safe_delays_ms: list[float] = []
        self.unanswered_pauses = 0
        self._paused_since_ns: int | None = None
        self._answered = False
        self._last_publish_ns = 0
        self._last_stamp_ns = 0
        self._last_boundary_ns = 0
        self.safe_taken_ms: list[float] = []
        self.safe_received_ms: list[float] = []
        self.safe_stamped_ms: list[float] = []
        self._round_trips_ns: list[int] = []
        self._command_log: list[tuple[int, float]] | None = [] if args.command_log else None
        self._msg = JointState()
        self._msg.name = list(JOINTS)
        self._pressure_msg = FluidPressure()
        state_qos = CONTROL_QOS if args.joint_states_qos == "reliable" else SENSOR_REALTIME_QOS
        self.pub = self.create_publisher(JointState, args.joint_states_topic, state_qos)
        self.pub_pressure = None
        if args.pressure_topic:
            self.pub_pressure = self.create_publisher(FluidPressure, args.pressure_topic, CONTROL_QOS)
        # Reliable, as forward_command_controller subscribes (SystemDefaultsQoS); --command-qos best_effort
        # as the simulator's driver cycle does (a reliable reader holds newer commands behind a lost one).
        qos = CONTROL_QOS if args.command_qos == "reliable" else SENSOR_REALTIME_QOS
        self._command_type = Float64MultiArray if args.command_type == "Float64MultiArray" else JointState
        self._on_message = (
            self._on_array if args.command_type == "Float64MultiArray" else self._on_joint_command
        )
        self._command_sub = self.create_subscription(
            self._command_type, args.command_topic, lambda msg: self._on_message(msg, None), qos
        )

    def take_commands(self) -> None:
        """The commands received since the last boundary, taken from the subscription directly with
        rmw's message info (its received timestamp; rclpy's EventsExecutor has no callback with it)."""
        handle = self._command_sub.handle
        with handle:
            for _ in range(DRAIN_MAX_EVENTS):
                taken = handle.take_message(self._command_type, False)
                if taken is None:
                    return
                self._on_message(taken[0], taken[1])

    def _on_array(self, msg: Any, info: Any) -> None:
        # forward_command_controller refuses a message without one value per joint it commands.
        if len(msg.data) == 1:
            self._command(float(msg.data[0]), 0, _received_ns(info))

    def _on_joint_command(self, msg: Any, info: Any) -> None:
        names = list(msg.name)
        values = list(getattr(msg, self.args.command_field))
        if self.args.command_joint in names and len(values) == len(names):
            stamp = msg.header.stamp
            self._command(
                float(values[names.index(self.args.command_joint)]),
                stamp.sec * 10**9 + stamp.nanosec,
                _received_ns(info),
            )

    def _command(self, u: float, stamp_ns: int, received_ns: int) -> None:
        """A command taken at ``now``; ``stamp_ns`` its stamp (0: none), ``received_ns`` its reception by
        this process's DDS (system clock, rmw's received timestamp; 0: not known)."""
        now = time.monotonic_ns()
        if not math.isfinite(u):
            return
        with self._lock:
            if self.first_command_ns is None:
                self.first_command_ns = now
            self.u = u
            self.u_stamp_ns = stamp_ns
            self.last_command_ns = now
            self.commands += 1
            if self._command_log is not None:
                self._command_log.append((now, u))
            known = stamp_ns and received_ns
            if known and self._paused_since_ns is None and self._answered_sample(stamp_ns) is not None:
                self._round_trips_ns.append(received_ns - stamp_ns)
            if self._paused_since_ns is not None and u == 0.0 and not self._answered:
                self._answered = True
                self.safe_delays_ms.append((now - self._last_publish_ns) * 1e-6)
                self.safe_taken_ms.append((now - self._last_boundary_ns) * 1e-6)
                if received_ns:
                    self.safe_received_ms.append((received_ns - self._last_stamp_ns) * 1e-6)
                if stamp_ns:
                    self.safe_stamped_ms.append((stamp_ns - self._last_stamp_ns) * 1e-6)

    def _answered_sample(self, stamp_ns: int) -> int | None:
        """The index of the sample a command stamped ``stamp_ns`` answers (None: none of the newest).
        The controller's stamps pass through float seconds: a few hundred nanoseconds off."""
        for sample_ns, index in self._sample_stamps.items():
            if abs(sample_ns - stamp_ns) < 10_000:
                return index
        return None

    def _paused(self, elapsed_s: float) -> bool:
        a = self.args
        if a.pause_for <= 0.0 or elapsed_s < a.pause_at:
            return False
        phase = elapsed_s - a.pause_at
        if a.pause_every > 0.0:
            if a.pause_count > 0 and phase >= a.pause_count * a.pause_every:
                return False
            phase %= a.pause_every
        elif phase >= a.pause_for:
            return False
        return bool(phase < a.pause_for)

    def run(self, executor: Any) -> None:
        """The 1 kHz loop until a stop signal or ``--duration``: at each boundary the commands received
        meanwhile (taken on this thread, as the simulator's driver cycle drains its executor: an
        executor in another thread let commands wait periods behind the interpreter lock), the
        sample published, the plant integrated over the period with the newest command."""
        a = self.args
        if a.fifo_priority > 0:
            # As ros2_control_node's update loop (SCHED_FIFO 50); a refusal only warns. Its DDS threads
            # below it, as the simulator as a driver has them (apply_process_tuning): at normal priority
            # an ordinary busy process delayed the commands' reception by periods (a load average of 10
            # on the 2-core VM, 2026-12-21: 31 % of the commands acted one period after their sample,
            # 88 % the run before at a lower load).
            note = fifo_priorities(a.fifo_priority, max(a.fifo_priority - HELPER_PRIORITY_BELOW, 1))
            print(f"{PROG}: cycle thread: {note}", file=sys.stderr, flush=True)
        start = time.monotonic_ns()
        offset_ns = steady_offset_ns()
        stamp = self._msg.header.stamp
        boundary = start
        end = start + round(a.duration * 1e9)
        velocity = [0.0, 0.0, 0.0]
        position = [0.0, 0.0, 0.0]
        effort = [0.0, 0.0, 0.0]
        msg = self._msg
        while not SHUTDOWN.is_set() and rclpy.utilities.ok() and boundary < end:
            now = time.monotonic_ns()
            if now < boundary:
                time.sleep((boundary - now) * 1e-9)
                continue
            self.take_commands()
            x = self.plant.state
            # Pauses count from the loop's first command (its start-up takes seconds).
            engaged = self.first_command_ns
            paused = engaged is not None and self._paused((boundary - engaged) * 1e-9)
            if not paused:
                with self._lock:
                    if self._paused_since_ns is not None and not self._answered:
                        self.unanswered_pauses += 1
                    self._paused_since_ns = None
                # The boundary's ROS time (system clock), as the simulator stamps its schedule: the
                # sample's time, not the moment this thread got to it.
                if abs(time.time_ns() - time.monotonic_ns() - offset_ns) > 100_000_000:
                    offset_ns = steady_offset_ns()  # the system clock stepped
                stamp_ns = boundary + offset_ns
                stamp.sec, stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
                self._sample_stamps[stamp_ns] = self.published
                if len(self._sample_stamps) > 64:
                    del self._sample_stamps[next(iter(self._sample_stamps))]
                msg.header.stamp = stamp
                position[1], position[2] = float(x[3]), float(x[0])
                velocity[1], velocity[2] = float(x[4]), math.nan if a.no_piston_velocity else float(x[1])
                effort[2] = float(x[2]) * self.area
                msg.position, msg.velocity, msg.effort = position, velocity, effort
                # CDR encoded here (eh_msgs_py.cdr, a third of rclpy's serialization), as the simulator does.
                self.pub.publish(encode_joint_state(msg))
                if self.pub_pressure is not None:
                    self._pressure_msg.header.stamp = stamp
                    self._pressure_msg.fluid_pressure = float(x[2])
                    self.pub_pressure.publish(encode_fluid_pressure(self._pressure_msg))
                self.published += 1
                self._last_publish_ns = time.monotonic_ns()
                self._last_stamp_ns = stamp_ns
                self._last_boundary_ns = boundary
            else:
                with self._lock:
                    if self._paused_since_ns is None:
                        self._paused_since_ns = boundary
                        self._answered = False
            with self._lock:
                timed_out = boundary - self.last_command_ns > round(a.command_timeout * 1e9)
                u = 0.0 if timed_out else self.u
                answered = self._answered_sample(self.u_stamp_ns)
                if answered is not None and not paused and not timed_out:
                    # published counts this boundary's sample: the previous one's command is 1 period old.
                    age = min(self.published - 1 - answered, 4)
                    self.command_age[age] = self.command_age.get(age, 0) + 1
            self.plant.step(u)
            executor.spin_once(timeout_sec=0.0)  # the other events (discovery, graph)
            boundary += PERIOD_NS
            # A stall of this process: the periods missed are integrated with the held command.
            while time.monotonic_ns() - boundary >= PERIOD_NS and boundary < end:
                self.plant.step(u)
                boundary += PERIOD_NS

    def report(self) -> dict[str, Any]:
        """What happened (the --report JSON)."""
        trips = sorted(self._round_trips_ns)
        return {
            "published": self.published,
            "commands": self.commands,
            "command_age_periods": {str(k): v for k, v in sorted(self.command_age.items())},
            "safe_delays_ms": self.safe_delays_ms,
            "safe_taken_ms": self.safe_taken_ms,
            "safe_received_ms": self.safe_received_ms,
            "safe_stamped_ms": self.safe_stamped_ms,
            "unanswered_pauses": self.unanswered_pauses,
            "round_trip_ms": (
                {
                    "count": len(trips),
                    "median": trips[len(trips) // 2] * 1e-6,
                    "p99": trips[min(len(trips) - 1, len(trips) * 99 // 100)] * 1e-6,
                    "max": trips[-1] * 1e-6,
                }
                if trips
                else {}
            ),
        }

    def write_command_log(self, path: Path) -> None:
        """``--command-log``: the commands received, ``t_ns,u``."""
        rows = self._command_log or []
        path.write_text("t_ns,u\n" + "".join(f"{t},{u!r}\n" for t, u in rows), encoding="utf-8")


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(prog=PROG, description="A stand-in for a ros2_control rig (the plant core).")
    p.add_argument("--duration", type=float, default=10.0, help="[s] wall time (default 10)")
    p.add_argument("--joint-states-topic", default="/joint_states")
    p.add_argument("--pressure-topic", default="", help="also publish P_L as FluidPressure here")
    p.add_argument("--command-topic", default="/valve_controller/commands")
    p.add_argument("--command-type", choices=sorted(COMMAND_TYPES), default="Float64MultiArray")
    p.add_argument("--command-joint", default="servovalve")
    p.add_argument("--command-field", choices=COMMAND_FIELDS, default="position")
    p.add_argument("--command-qos", choices=("reliable", "best_effort"), default="reliable")
    p.add_argument("--command-timeout", type=float, default=0.1, help="[s] valve centred without command")
    p.add_argument("--no-piston-velocity", action="store_true", help="piston velocity NaN (no sensor)")
    p.add_argument("--plant-file", default=None, help="plant YAML (default eh_plant_sim's)")
    p.add_argument(
        "--pause-at",
        type=float,
        default=0.0,
        help="[s] /joint_states stops this long after the first command",
    )
    p.add_argument("--pause-for", type=float, default=0.0, help="[s] for this long (0: never)")
    p.add_argument("--pause-every", type=float, default=0.0, help="[s] and again this often (0: once)")
    p.add_argument("--fifo-priority", type=int, default=50, help="SCHED_FIFO of the loop thread (0: off)")
    p.add_argument("--pause-count", type=int, default=0, help="at most this many pauses (0: no limit)")
    p.add_argument("--report", type=Path, help="JSON file of the counts and safe-command delays")
    p.add_argument("--command-log", type=Path, help="CSV of every command received (t_ns steady, u)")
    p.add_argument(
        "--joint-states-qos",
        choices=("reliable", "best_effort"),
        default="reliable",
        help="/joint_states reliable (joint_state_broadcaster's) or best effort (a relay)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m eh_bringup.rig_standin``."""
    args = build_parser().parse_args(argv)
    dds_profile_env(os.environ)
    rclpy.init(args=[PROG], signal_handler_options=SignalHandlerOptions.NO)
    install_shutdown_signals()
    stop_with_parent()
    node = RigStandin(args)
    # The EventsExecutor: rclpy's SingleThreadedExecutor took about 200 commands a second here.
    executor = make_executor("events")
    executor.add_node(node)
    freeze_heap()
    try:
        node.run(executor)
    except KeyboardInterrupt:
        pass
    finally:
        report = node.report()
        print(f"{PROG}: {json.dumps(report)}", file=sys.stderr, flush=True)
        if args.report is not None:
            args.report.write_text(json.dumps(report) + "\n", encoding="utf-8")
        if args.command_log is not None:
            node.write_command_log(args.command_log)
        executor.shutdown()
        node.destroy_node()
        rclpy.utilities.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
