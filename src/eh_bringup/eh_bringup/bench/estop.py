"""The latched e-stop and the plausibility faults (issue 29): printed figures, no assertion.

    python -m eh_bringup.bench estop                  # everything (real-time parts: run under the lock)
    python -m eh_bringup.bench.estop --parts frozen   # only the lockstep frozen-sensor detection

Parts (``--parts``, comma-separated):

- ``estop``: the real-time loop (``eh-bringup``'s run, composed layout and ``--layout driver``), this
  process publishing ``/eh/estop`` and calling ``~/reset_estop`` as an operator's panel would, the
  figures from the controller's own tick log (``controller.csv``: steady time, the clock of this
  process's ``time.monotonic``). Per layout and engagement: the time from the e-stop's publication
  to the first tick with u = 0 (an upper bound of "centred within 2 periods of the message's
  arrival": it includes the DDS trip to the controller); the ticks other than 0 after it and before
  the reset (goal 0), the panel's release included; the time from
  the reset to tracking again (|x1 - r| below 1 mm for 0.2 s; goal 1 s).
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
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Bool
from std_srvs.srv import Trigger  # type: ignore[import-untyped]

from eh_bringup.bringup import SIMULATOR, RunOptions, run_stack
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics
from eh_msgs_py.qos import DIAGNOSTICS_QOS, ESTOP_QOS
from eh_msgs_py.runtime.environment import lease_domain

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
    """This process as the operator's panel (a node of its own); it watches only /diagnostics (10 Hz)."""

    def __init__(self, domain: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("estop_bench_panel", context=self.context)
        self.tracking = threading.Event()

        def on_diag(msg: Any) -> None:
            for status in diag.parse_diagnostics(msg):
                if status.name == diag.CONTROLLER_STATUS and status.message == "tracking":
                    self.tracking.set()

        ns = topics.DEFAULT_NAMESPACE
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diag, DIAGNOSTICS_QOS)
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
        """Publish the e-stop state; the steady time [s] of the publication (the controller's clock)."""
        sent = time.monotonic()
        self.pub.publish(Bool(data=engaged))
        return sent

    def reset(self) -> tuple[bool, float]:
        """Call ~/reset_estop: (accepted, steady time the answered request was sent: the reset acts
        between that and the answer)."""
        self.client.wait_for_service(timeout_sec=30.0)
        for _ in range(10):
            sent = time.monotonic()
            future = self.client.call_async(Trigger.Request())
            end = time.monotonic() + 3.0
            while not future.done() and time.monotonic() < end:
                time.sleep(0.002)
            if future.done():
                return bool(future.result().success), sent
        return False, math.nan

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _tracking_after(log: np.ndarray, t0: float) -> float:
    """Seconds from ``t0`` until |x1 - r| < TRACK_MM for TRACK_HOLD_S in the controller's log (nan: never)."""
    rows = log[(log["t"] >= t0) & np.isfinite(log["x1"])]
    good_since: float | None = None
    for t, x1, r in zip(rows["t"], rows["x1"], rows["r"], strict=True):
        if abs(x1 - r) * 1e3 < TRACK_MM:
            good_since = t if good_since is None else good_since
            if t - good_since >= TRACK_HOLD_S:
                return float(good_since - t0)
        else:
            good_since = None
    return math.nan


def _estop_layout(layout: str, tmp: Path, engagements: int) -> None:
    run_dir = tmp / f"estop-{layout}"
    events: list[tuple[float, float, bool, float]] = []
    with lease_domain() as lease:
        panel = _Panel(lease.domain_id)
        options = RunOptions(
            mode="realtime",
            duration=10.0 + 6.0 * engagements,
            record=False,
            run_dir=run_dir,
            progress=False,
            layout=layout,
            domain_id=lease.domain_id,
        )
        runner = threading.Thread(target=run_stack, args=(options,), daemon=True)
        runner.start()
        try:
            panel.tracking.wait(timeout=120.0)
            time.sleep(3.0)
            for _ in range(engagements):
                sent = panel.publish(True)
                time.sleep(1.0)
                released = panel.publish(False)
                time.sleep(1.0)
                ok, reset_at = panel.reset()
                events.append((sent, released, ok, reset_at))
                time.sleep(3.0)
        finally:
            runner.join(timeout=180.0)
            panel.close()
    log = np.genfromtxt(run_dir / "controller.csv", delimiter=",", names=True)
    period = 1e-3
    for n, (sent, _released, ok, reset_at) in enumerate(events):
        window = log[(log["t"] >= sent) & (log["t"] <= reset_at)]
        zero = window["t"][window["u"] == 0.0]
        centred_at = zero[0] if zero.size else math.nan
        centred = centred_at - sent
        after = window[window["t"] > centred_at]
        bad = int((after["u"] != 0.0).sum())
        back = _tracking_after(log, reset_at)
        print(
            f"{layout:>9} {n + 1:>3} {centred * 1e3:14.2f} {centred / period:9.1f} "
            f"{bad:>8} of {after.size:<6} {ok!s:>6} {back:12.3f}"
        )


def _estop(tmp: Path, engagements: int) -> None:
    print(
        "e-stop in real time (the controller's tick log): publication -> every tick 0 until the reset; "
        "reset -> tracking"
    )
    print(
        f"{'layout':>9} {'#':>3} {'centred [ms]':>14} {'periods':>9} {'u != 0':>8}    {'reset':>6} "
        f"{'tracking [s]':>12}"
    )
    for layout in ("composed", "driver"):
        _estop_layout(layout, tmp, engagements)
    print(
        "centred: from this process's publication (the DDS trip included) to the first tick with u = 0;\n"
        "u != 0: the ticks after it up to the reset that were not 0. Goals: centred within 2 periods of the\n"
        "message's arrival; 0 ticks other than 0 until the reset; tracking (|x1 - r| < "
        f"{TRACK_MM:g} mm for {TRACK_HOLD_S:g} s) within 1 s of the reset\n"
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
