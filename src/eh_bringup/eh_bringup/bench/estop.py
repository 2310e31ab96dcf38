"""The latched e-stop and the plausibility faults (issue 29): printed figures, no assertion.

    python -m eh_bringup.bench estop                  # everything (real-time parts: run under the lock)
    python -m eh_bringup.bench.estop --parts frozen   # only the lockstep frozen-sensor detection

Parts (``--parts``, comma-separated):

- ``estop``: the real-time loop (``eh-bringup``'s run, composed layout and ``--layout driver``), this
  process publishing ``/eh/estop`` and calling ``~/reset_estop`` as an operator's panel would. Per
  layout and engagement: the time from the e-stop's publication to the first command u = 0 after
  which no other command came (an upper bound of "centred within 2 periods of the message's
  arrival": it includes the DDS trip to the controller and the command's trip back); the commands
  other than 0 between that and the reset (goal 0), also across the panel's release; the time from
  the reset to tracking again (|x1 - r| below 1 mm for 0.2 s, from the joint_states and reference
  messages matched by stamp; goal 1 s).
- ``frozen``: lockstep runs (deterministic; rig sensors) with the simulator's position frozen at
  several instants of the Chen run: the time from the freeze to the controller's first safe command
  (goal 50 ms), and whether |u| was above ``plausibility.frozen_min_command`` at the freeze.
- ``rig60``: a 60 s real-time run with the rig sensors (composed): the plausibility faults counted
  (goal 0), beside the run's other faults.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger  # type: ignore[import-untyped]

from eh_bringup.bringup import SIMULATOR, RunOptions, run_stack
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS, ESTOP_QOS, SENSOR_REALTIME_QOS
from eh_msgs_py.rosenv import lease_domain

TRACK_MM = 1.0
TRACK_HOLD_S = 0.2
FREEZE_AT_S = (1.0, 1.7, 2.4, 3.1, 3.8)


def _frozen(tmp: Path) -> None:
    print("frozen position sensor (lockstep, rig sensors): freeze -> first safe command")
    print(f"{'freeze at [s]':>14} {'|u| at freeze':>14} {'detected after [ms]':>20} {'faults':>7}")
    delays = []
    for at in FREEZE_AT_S:
        run_dir = tmp / f"frozen-{at:g}"
        params = {"sensors_preset": "rig", "sensor_fault.kind": "freeze", "sensor_fault.start_s": at}
        params["sensor_fault.duration_s"] = 0.3
        result = run_stack(
            RunOptions(
                mode="lockstep",
                duration=at + 0.5,
                record=False,
                run_dir=run_dir,
                progress=False,
                node_params={SIMULATOR.name: params},
            )
        )
        log = np.genfromtxt(result.controller_log, delimiter=",", names=True)
        t = log["t"] - log["t"][0]
        after = (log["ok"] == 0) & (t >= at - 1e-9)
        first = t[after][0] if after.any() else math.nan
        u_at = float(abs(log["u"][np.argmin(abs(t - at))]))
        faults = result.statuses[diag.CONTROLLER_STATUS].number("faults_total")
        delays.append((first - at) * 1e3)
        print(f"{at:14.1f} {u_at:14.4f} {(first - at) * 1e3:20.1f} {faults!s:>7}")
    print(f"worst detection {max(delays):.1f} ms (goal 50 ms)\n")


def _rig60(tmp: Path) -> None:
    result = run_stack(
        RunOptions(
            mode="realtime",
            duration=60.0,
            record=False,
            run_dir=tmp / "rig60",
            progress=False,
            node_params={SIMULATOR.name: {"sensors_preset": "rig"}},
        )
    )
    final = result.statuses[diag.CONTROLLER_STATUS]
    print("60 s real time, composed, rig sensors:")
    for key in (
        diag.KEY_PLAUSIBILITY_JUMPS_TOTAL,
        diag.KEY_PLAUSIBILITY_FROZEN_TOTAL,
        "faults_total",
        diag.KEY_SAFE_TICKS_TOTAL,
        diag.KEY_TICKS_TOTAL,
    ):
        print(f"  {key:<28} {final.values.get(key)}")
    print("  goal: 0 plausibility faults\n")


class _Panel:
    """This process as the operator's panel and an observer of the loop (a probe node of its own)."""

    def __init__(self, domain: int) -> None:
        self._bool, self._trigger = Bool, Trigger
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("estop_bench_panel", context=self.context)
        self.commands: list[tuple[float, float]] = []
        self.positions: dict[int, float] = {}
        self.references: dict[int, float] = {}
        self.position_times: list[tuple[float, int]] = []
        self._lock = threading.Lock()

        def on_command(msg: Any) -> None:
            with self._lock:
                self.commands.append((time.monotonic(), float(msg.effort[0])))

        def stamp(msg: Any) -> int:
            return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

        def on_piston(msg: Any) -> None:
            with self._lock:
                k = stamp(msg)
                self.positions[k] = float(msg.position[0])
                self.position_times.append((time.monotonic(), k))

        def on_reference(msg: Any) -> None:
            with self._lock:
                self.references[stamp(msg)] = float(msg.position[0])

        ns = topics.DEFAULT_NAMESPACE
        self.node.create_subscription(
            JointState, topics.SERVOVALVE_COMMAND.resolve(ns), on_command, CONTROL_QOS
        )
        self.node.create_subscription(
            JointState, topics.JOINT_STATES.resolve(ns), on_piston, SENSOR_REALTIME_QOS
        )
        self.node.create_subscription(JointState, topics.REFERENCE.resolve(ns), on_reference, CONTROL_QOS)
        self.pub = self.node.create_publisher(Bool, topics.ESTOP.resolve(ns), ESTOP_QOS)
        self.client = self.node.create_client(Trigger, f"{ns}/controller_node/reset_estop")
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.01)

    def publish(self, engaged: bool) -> float:
        sent = time.monotonic()
        self.pub.publish(self._bool(data=engaged))
        return sent

    def reset(self) -> tuple[bool, str, float]:
        self.client.wait_for_service(timeout_sec=30.0)
        for _ in range(10):
            sent = time.monotonic()
            future = self.client.call_async(self._trigger.Request())
            end = time.monotonic() + 3.0
            while not future.done() and time.monotonic() < end:
                time.sleep(0.005)
            if future.done():
                result = future.result()
                return bool(result.success), str(result.message), sent
        return False, "no answer", math.nan

    def commands_since(self, t0: float) -> list[tuple[float, float]]:
        with self._lock:
            return [c for c in self.commands if c[0] >= t0]

    def tracking_since(self, t0: float) -> float:
        """Seconds from ``t0`` until |x1 - r| < TRACK_MM for TRACK_HOLD_S (nan: never)."""
        with self._lock:
            samples = [(t, k) for t, k in self.position_times if t >= t0 and k in self.references]
            errors = [(t, abs(self.positions[k] - self.references[k]) * 1e3) for t, k in samples]
        good_since: float | None = None
        for t, e in errors:
            if e < TRACK_MM:
                good_since = t if good_since is None else good_since
                if t - good_since >= TRACK_HOLD_S:
                    return good_since - t0
            else:
                good_since = None
        return math.nan

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _centred_after(commands: list[tuple[float, float]], sent: float) -> float:
    """Seconds from ``sent`` to the first command 0 after which every command is 0 (nan: none)."""
    last_nonzero = max((t for t, u in commands if u != 0.0), default=sent)
    zero = [t for t, u in commands if u == 0.0 and t >= last_nonzero]
    return zero[0] - sent if zero else math.nan


def _estop_layout(layout: str, tmp: Path, engagements: int) -> None:
    with lease_domain() as lease:
        domain = lease.domain_id
        panel = _Panel(domain)
        options = RunOptions(
            mode="realtime",
            duration=8.0 + 6.0 * engagements,
            record=False,
            run_dir=tmp / f"estop-{layout}",
            progress=False,
            layout=layout,
            domain_id=domain,
        )
        runner = threading.Thread(target=run_stack, args=(options,), daemon=True)
        runner.start()
        try:
            end = time.monotonic() + 120.0
            while time.monotonic() < end and not any(u != 0.0 for _, u in panel.commands_since(0.0)):
                time.sleep(0.1)
            time.sleep(3.0)
            for n in range(engagements):
                sent = panel.publish(True)
                time.sleep(1.0)
                released = panel.publish(False)
                time.sleep(1.0)
                ok, _message, reset_at = panel.reset()
                latched = [u for t, u in panel.commands_since(sent) if t < reset_at]
                centred = _centred_after([c for c in panel.commands_since(sent) if c[0] < released], sent)
                nonzero = sum(1 for t, u in panel.commands_since(sent + centred) if t < reset_at and u != 0.0)
                time.sleep(2.0)
                back = panel.tracking_since(reset_at)
                print(
                    f"{layout:>9} {n + 1:>3} {centred * 1e3:14.2f} {centred / 1e-3:13.1f} "
                    f"{nonzero:>8} of {len(latched):<6} {ok!s:>6} {back:12.3f}"
                )
                time.sleep(1.0)
        finally:
            runner.join(timeout=120.0)
            panel.close()


def _estop(tmp: Path, engagements: int) -> None:
    print("e-stop in real time: publication -> centred (the round trip included), latched, reset -> tracking")
    print(
        f"{'layout':>9} {'#':>3} {'centred [ms]':>14} {'periods':>13} {'u != 0':>8}    {'reset':>6} "
        f"{'tracking [s]':>12}"
    )
    for layout in ("composed", "driver"):
        _estop_layout(layout, tmp, engagements)
    print(
        "goals: centred within 2 periods of the message's arrival; 0 commands other than 0 until the reset; "
        f"tracking (|e| < {TRACK_MM:g} mm for {TRACK_HOLD_S:g} s) within 1 s of the reset\n"
    )


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", default="estop,frozen,rig60")
    parser.add_argument("--engagements", type=int, default=3)
    args = parser.parse_args(argv)
    parts = args.parts.split(",")
    with tempfile.TemporaryDirectory(prefix="eh-bench-estop-") as tmp:
        if "estop" in parts:
            _estop(Path(tmp), args.engagements)
        if "frozen" in parts:
            _frozen(Path(tmp))
        if "rig60" in parts:
            _rig60(Path(tmp))


if __name__ == "__main__":
    main()
