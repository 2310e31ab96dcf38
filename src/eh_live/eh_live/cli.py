"""``eh-live``: watch the loop live in Foxglove (a Foxglove WebSocket server), from DDS or from a bag."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import threading
import time
from pathlib import Path

import foxglove

from eh_live.layout import layout_json, shipped_layout
from eh_live.server import DEFAULT_BACKLOG, DEFAULT_HOST, DEFAULT_PORT, LiveServer
from eh_msgs_py import topics
from eh_msgs_py.runtime.signals import SHUTDOWN, install_shutdown_signals

DESCRIPTION = """\
Watch the loop live in Foxglove: a Foxglove WebSocket server (foxglove-sdk) relaying the loop's
decimated views from DDS (view/tracking, view/valve, view/pressure at 100 Hz as min/max/last per
10 ms, view/state and view/loop at 10 Hz, and /diagnostics), or playing a recorded bag with the
Foxglove playback controls (--bag). Open it in the Foxglove app with "Open connection", Foxglove
WebSocket, ws://HOST:PORT, and import the layout (--print-layout-path shows where it is).

The loop never waits for eh-live: its views are best effort, and a client that does not read loses
its oldest messages (counted as slow-client episodes), not the loop's time.
"""

EPILOG = """\
examples:
  eh-live                                  # the loop in /eh on this machine, ws://127.0.0.1:8765
  eh-live --namespace /rig2 --port 8766    # another loop
  eh-live --host 0.0.0.0                   # open to the network (on purpose: no authentication)
  eh-live --bag bags/20261221-101500       # play a recorded run (its views, or derived from 1 kHz)
  eh-live --write-layout layout.json       # the Foxglove layout for another namespace (--namespace)

The first line on stdout is "eh-live: serving ws://HOST:PORT" once the server listens (with --port 0
the port chosen). At exit (SIGINT, SIGTERM, --duration) a summary goes to stdout as one JSON line.
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="eh-live",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST})")
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: any free port)"
    )
    parser.add_argument(
        "--namespace",
        default=topics.DEFAULT_NAMESPACE,
        help=f"the loop's namespace (default {topics.DEFAULT_NAMESPACE}); ROS_DOMAIN_ID from the environment",
    )
    parser.add_argument(
        "--bag", type=Path, help="play this bag (rosbag2 folder or .mcap file) instead of DDS"
    )
    parser.add_argument("--speed", type=float, default=1.0, help="--bag: playback speed (default 1)")
    parser.add_argument(
        "--all", action="store_true", help="--bag: play every topic of the bag, the 1 kHz ones too"
    )
    parser.add_argument(
        "--exit-at-end", action="store_true", help="--bag: exit when playback reaches the end"
    )
    parser.add_argument(
        "--backlog",
        type=int,
        default=DEFAULT_BACKLOG,
        help=f"messages queued per client before its oldest are dropped (default {DEFAULT_BACKLOG})",
    )
    parser.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0: never)")
    parser.add_argument(
        "--stats", type=float, default=0.0, help="print the counters every this many seconds (0: never)"
    )
    parser.add_argument(
        "--write-layout", type=Path, help="write the Foxglove layout for --namespace and exit"
    )
    parser.add_argument(
        "--print-layout-path", action="store_true", help="print the path of the shipped layout and exit"
    )
    return parser


def _summary(server: LiveServer, started: float, extra: dict[str, object] | None = None) -> None:
    out = {"eh_live": server.stats(), "wall_s": round(time.monotonic() - started, 3), **(extra or {})}
    print(json.dumps(out), flush=True)


def _wait(server: LiveServer, started: float, args: argparse.Namespace, done: threading.Event) -> None:
    """Until SIGINT/SIGTERM, --duration or ``done``; the status line every --stats seconds."""
    next_stats = started + args.stats if args.stats > 0 else float("inf")
    while not SHUTDOWN.is_set() and not done.is_set():
        now = time.monotonic()
        if args.duration > 0 and now - started >= args.duration:
            break
        if now >= next_stats:
            print(f"eh-live: {json.dumps(server.stats())}", file=sys.stderr, flush=True)
            next_stats = now + args.stats
        SHUTDOWN.wait(0.1)


def _serve_bag(args: argparse.Namespace) -> int:
    from eh_live.playback import PlaybackError, Player, load_bag  # noqa: PLC0415

    try:
        bag = load_bag(args.bag, play_all=args.all)
    except (PlaybackError, OSError) as err:
        print(f"eh-live: {err}", file=sys.stderr)
        return 2
    player = Player(bag, speed=args.speed, exit_at_end=args.exit_at_end)
    server = LiveServer(
        args.host,
        args.port,
        backlog=args.backlog,
        playback_time_range=bag.time_range,
        playback_handler=player.on_request,
    )
    player.attach(server)
    server.subscribe_hook = player.start_if_idle
    started = time.monotonic()
    print(f"eh-live: serving ws://{args.host}:{server.port}", flush=True)
    print(
        f"eh-live: {args.bag}: {len(bag.messages)} messages on {len(bag.types)} topics"
        + (" (views derived from the 1 kHz topics)" if bag.derived else ""),
        file=sys.stderr,
        flush=True,
    )
    thread = threading.Thread(target=player.run, name="eh-live-player", daemon=True)
    thread.start()
    done = player.finished if args.exit_at_end else threading.Event()
    try:
        _wait(server, started, args, done)
    finally:
        player.stop_event.set()
        thread.join(timeout=2.0)
        _summary(server, started, {"played": player.played})
        server.stop()
    return 0


def _serve_dds(args: argparse.Namespace) -> int:
    import rclpy  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

    from eh_live.relay import RelayNode  # noqa: PLC0415
    from eh_msgs_py.runtime.startup import start_node  # noqa: PLC0415

    server = LiveServer(args.host, args.port, backlog=args.backlog)
    ros_args = ["eh-live", "--ros-args", "-r", f"__ns:={args.namespace}"]
    node = start_node(lambda: RelayNode(server), "eh-live", ros_args)
    started = time.monotonic()
    print(f"eh-live: serving ws://{args.host}:{server.port}", flush=True)
    print(f"eh-live: relaying {', '.join(node.topic_names)}", file=sys.stderr, flush=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    done = threading.Event()
    spinner = threading.Thread(target=_wait, args=(server, started, args, done), daemon=True)
    spinner.start()
    try:
        while spinner.is_alive() and rclpy.utilities.ok():
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        done.set()
        executor.remove_node(node)
        node.destroy_node()
        rclpy.utilities.try_shutdown()
        _summary(server, started)
        server.stop()
    return 0


def main(argv: list[str] | None = None) -> None:
    """Console script ``eh-live``."""
    args = _parser().parse_args(argv)
    if args.write_layout is not None:
        args.write_layout.write_text(layout_json(args.namespace), encoding="utf-8")
        print(f"eh-live: wrote {args.write_layout}")
        return
    if args.print_layout_path:
        print(shipped_layout())
        return
    if args.speed <= 0 or args.backlog < 1:
        print("eh-live: --speed must be > 0 and --backlog >= 1", file=sys.stderr)
        sys.exit(2)
    logging.basicConfig(level=logging.WARNING, format="eh-live: %(name)s: %(message)s")
    # Forwards the SDK's log to Python logging (before the server starts): its "outbox full" reports
    # are counted (LiveServer), its INFO lines stay below the WARNING shown.
    foxglove.set_log_level("INFO")
    install_shutdown_signals()
    try:
        status = _serve_bag(args) if args.bag is not None else _serve_dds(args)
    except RuntimeError as err:  # the SDK could not bind the address
        print(f"eh-live: {err}", file=sys.stderr)
        status = 2
    sys.exit(status)


if __name__ == "__main__":
    main()
