"""``python -m eh_bringup.bench live``: what watching the loop live costs it (issue 32).

Part 1, in this process: the decimator's cost per control step (:class:`eh_msgs_py.views.ViewDecimator`:
``add`` per step, the window's reduction and encoding once per 10 ms) and an rclpy publication of
one view's bytes with no subscriber.

Part 2: real-time runs of ``eh-bringup run`` (composed, recorded, the default preset) side by side, in
alternating rounds:

- ``no views``: the controller's ``views`` parameter false (nothing decimated or published);
- ``views``: the default (the views published, nobody watching);
- ``eh-live + client``: ``eh-live`` relaying the views from DDS, one Foxglove WebSocket client (a
  process of its own) subscribed to every channel and reading;
- ``eh-live + stalled client``: the same client stops reading for ``--stall`` seconds (10) in the
  middle of the run, then reads what is left.

Per run: tracking (RMS, max error), watchdog faults, the controller's step time (its /diagnostics
compute mean and max, views included), the loop's CPU (cores, the run's processes), eh-live's CPU
(cores over the run), the views the loop published (the bag's), eh-live took from DDS, and the client
received, and eh-live's slow-client episodes. Run it under the real-time lock:
``flock /tmp/eh-rt.lock .venv/bin/python -m eh_bringup.bench live``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

from eh_bringup.bench.loop import figures
from eh_bringup.bringup import CONTROLLER, RunOptions, run_stack
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics, views
from eh_msgs_py.runtime.environment import lease_domain, local_ros_env

VARIANTS = ("no views", "views", "eh-live + client", "eh-live + stalled client")
BIN = Path(sys.executable).parent


def decimator_cost() -> None:
    """Part 1: per-step and per-window cost of the decimator, and one publication."""
    decimator = views.ViewDecimator()
    stamp = 1.8e9
    k = 0

    def step() -> None:
        nonlocal k
        k += 1
        decimator.add(stamp + k * 1e-3, 0.01, 0.0101, 0.001, 1e-5, 2e6)

    n = 200_000
    per_step = timeit.timeit(step, number=n) / n
    windows = decimator.windows_total
    closing = views.ViewDecimator()
    for i in range(9):
        closing.add(stamp + i * 1e-3, 0.01, 0.0101, 0.001, 1e-5, 2e6)
    per_window = timeit.timeit(lambda: closing.messages(closing_envelope(closing)), number=20_000) / 20_000
    publish = _publish_cost(closing.messages(closing_envelope(closing))[0][1])
    print("decimator (this process, median of the runs of timeit):")
    print(
        f"  add() per control step, windows closing as they come: {per_step * 1e6:.2f} us ({windows} windows)"
    )
    print(f"  one window reduced and encoded (3 views): {per_window * 1e6:.1f} us, once per 10 steps")
    print(f"  one view published (rclpy, bytes, no subscriber): {publish * 1e6:.1f} us, 3 per 10 steps")


def closing_envelope(decimator: views.ViewDecimator) -> views.Envelope:
    """An envelope of the decimator's current rows, the rows kept (for repeated timing)."""
    rows = list(decimator._rows)
    envelope = decimator.close()
    decimator._rows = rows
    return envelope


def _publish_cost(data: bytes) -> float:
    import rclpy  # noqa: PLC0415
    import rclpy.context  # noqa: PLC0415
    from sensor_msgs.msg import JointState  # noqa: PLC0415

    from eh_msgs_py.qos import VIEW_QOS  # noqa: PLC0415

    with lease_domain() as lease:
        os.environ.update(local_ros_env(lease.domain_id, force=True))
        context = rclpy.context.Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node("bench_views", context=context)
            publisher = node.create_publisher(JointState, views.TRACKING.name, VIEW_QOS)
            n = 5000
            cost = timeit.timeit(lambda: publisher.publish(data), number=n) / n
            node.destroy_node()
            return cost
        finally:
            rclpy.shutdown(context=context)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_once(variant: str, duration: float, stall: float) -> dict[str, float]:
    """One real-time run of ``variant``; its figures."""
    with tempfile.TemporaryDirectory(prefix="bench-live-") as tmp, lease_domain() as lease:
        run_dir = Path(tmp)
        env = local_ros_env(lease.domain_id, force=True)
        live = client = None
        live_cpu0 = 0.0
        if variant.startswith("eh-live"):
            live = subprocess.Popen(
                [str(BIN / "eh-live"), "--port", "0"],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
            assert live.stdout is not None
            url = live.stdout.readline().split()[-1]
            live_cpu0 = _cpu_seconds(live.pid)
            stall_args = ["--stall-after", str(duration / 2 - stall / 2), "--stall", str(stall)]
            client = subprocess.Popen(
                [sys.executable, "-m", "eh_bringup.bench.live", "--client", url]
                + (stall_args if "stalled" in variant else []),
                env=env,
                stdout=subprocess.PIPE,
                text=True,
            )
            time.sleep(1.0)  # subscribed before the loop starts
        started = time.monotonic()
        try:
            result = run_stack(
                RunOptions(
                    mode="realtime",
                    duration=duration,
                    record=True,
                    run_dir=run_dir,
                    bag_dir=run_dir / "bag",
                    progress=False,
                    domain_id=lease.domain_id,
                    node_params={CONTROLLER.name: {"views": variant != "no views"}},
                )
            )
            out = figures(result, duration)
            windows = [s for s in result.controller_history if s.number(diag.KEY_COMPUTE_MEAN) is not None]
            out["step_mean_us"] = 1e6 * statistics.median(
                s.number(diag.KEY_COMPUTE_MEAN) or 0.0 for s in windows
            )
            out["step_max_us"] = 1e6 * max(s.number(diag.KEY_COMPUTE_MAX) or 0.0 for s in windows)
            out["published"] = float(
                _recorded(run_dir / "bag", views.TRACKING.resolve(topics.DEFAULT_NAMESPACE))
            )
            if live is not None and client is not None:
                wall = time.monotonic() - started
                out["live_cores"] = (_cpu_seconds(live.pid) - live_cpu0) / wall
                client.send_signal(signal.SIGINT)
                got = json.loads((client.communicate(timeout=60)[0] or "{}").strip().splitlines()[-1])
                live.send_signal(signal.SIGINT)
                summary = json.loads(live.communicate(timeout=30)[0].strip().splitlines()[-1])["eh_live"]
                out["relayed"] = float(summary["received"][views.TRACKING.resolve(topics.DEFAULT_NAMESPACE)])
                out["client_got"] = float(got.get("tracking", 0))
                out["slow_episodes"] = float(summary["slow_client_episodes"])
            return out
        finally:
            for proc in (client, live):
                if proc is not None and proc.poll() is None:
                    proc.kill()
                    proc.communicate()


def _recorded(bag: Path, topic: str) -> int:
    from mcap.reader import make_reader  # noqa: PLC0415

    count = 0
    for part in sorted(bag.glob("*.mcap")):
        with part.open("rb") as handle:
            summary = make_reader(handle).get_summary()
            if summary is None:
                continue
            ids = [cid for cid, c in summary.channels.items() if c.topic == topic]
            stats = summary.statistics
            if stats is not None:
                count += sum(stats.channel_message_counts.get(cid, 0) for cid in ids)
    return count


def client_main(url: str, stall_after: float, stall: float) -> None:
    """A Foxglove WebSocket client subscribed to every channel; counts the view/tracking messages;
    stops reading for ``stall`` s, ``stall_after`` s after the first of them; at SIGINT prints its
    counts as JSON."""
    from websockets.exceptions import ConnectionClosed  # noqa: PLC0415
    from websockets.sync.client import connect  # noqa: PLC0415
    from websockets.typing import Subprotocol  # noqa: PLC0415

    stop = False

    def on_signal(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_signal)
    tracking = views.TRACKING.resolve(topics.DEFAULT_NAMESPACE)
    counts = {"tracking": 0, "messages": 0}
    with connect(url, subprotocols=[Subprotocol("foxglove.sdk.v1")], max_size=None) as ws:
        channels: dict[int, str] = {}
        subscribed = False
        tracking_sub = -1
        first = math.inf  # when the first view/tracking message came (the loop runs)
        stalled = stall <= 0
        while not stop:
            if not stalled and time.monotonic() - first >= stall_after:
                time.sleep(stall)
                stalled = True
            try:
                frame = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    channels.update({c["id"]: c["topic"] for c in msg["channels"]})
                    if not subscribed and tracking in channels.values():
                        subs = [{"id": cid, "channelId": cid} for cid in channels]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        tracking_sub = next(cid for cid, t in channels.items() if t == tracking)
                        subscribed = True
                continue
            if frame[0] == 1:
                counts["messages"] += 1
                if int.from_bytes(frame[1:5], "little") == tracking_sub:
                    counts["tracking"] += 1
                    first = min(first, time.monotonic())
    print(json.dumps(counts), flush=True)


COLUMNS = (
    "rms_mm",
    "max_mm",
    "faults_per_min",
    "step_mean_us",
    "step_max_us",
    "cores",
    "live_cores",
    "published",
    "relayed",
    "client_got",
    "slow_episodes",
)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench live", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--duration", type=float, default=20.0, help="seconds per run (default 20)")
    parser.add_argument(
        "--rounds", type=int, default=2, help="alternating rounds of the variants (default 2)"
    )
    parser.add_argument("--stall", type=float, default=10.0, help="how long the stalled client stops reading")
    parser.add_argument("--client", help=argparse.SUPPRESS)
    parser.add_argument("--stall-after", type=float, default=0.0, help=argparse.SUPPRESS)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.client:
        client_main(args.client, args.stall_after, args.stall)
        return
    decimator_cost()
    results: dict[str, list[dict[str, float]]] = {v: [] for v in VARIANTS}
    for _ in range(args.rounds):
        for variant in VARIANTS:
            results[variant].append(run_once(variant, args.duration, args.stall))
    print(
        f"\nreal-time runs, composed, {args.duration:g} s each, {args.rounds} alternating rounds "
        f"(the stalled client stops reading {args.stall:g} s in the middle of the run):"
    )
    print("| variant | " + " | ".join(f"{c} median / worst" for c in COLUMNS) + " |")
    print("|---|" + "---|" * len(COLUMNS))
    for variant, runs in results.items():
        cells = []
        for column in COLUMNS:
            values = [r[column] for r in runs if column in r and math.isfinite(r[column])]
            if not values:
                cells.append("-")
                continue
            worst = min(values) if column in ("published", "relayed", "client_got") else max(values)
            cells.append(f"{statistics.median(values):.3g} / {worst:.3g}")
        print(f"| {variant} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
