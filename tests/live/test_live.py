"""eh-live end to end: a Foxglove WebSocket client (another process than eh-live, as the Foxglove app
is) on a running real-time loop and on its bag; the envelopes checked against the bag's 1 kHz data.

One real-time run (composed, 4 s, recorded) serves the module: ``eh-live`` relays its views from DDS
to the client while it runs; then ``eh-live --bag`` plays the bag to a new client. Every envelope a
client receives must be the min / max / last of the bag's 1 kHz samples of its 10 ms window, exactly
(the same floats), and carry its sample count. Run it under the real-time lock:
``flock /tmp/eh-rt.lock .venv/bin/pytest tests/live/test_live.py``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from helpers.foxglove_client import FoxgloveClient, disconnect_mid_message
from mcap.reader import make_reader

from eh_live.layout import PLOTS, build_layout, layout_json, shipped_layout, state_path
from eh_msgs_py import cdr, topics, views
from eh_msgs_py.runtime.environment import lease_domain, local_ros_env

BIN = Path(sys.executable).parent
NS = topics.DEFAULT_NAMESPACE
VIEW_NAMES = {t.resolve(NS) for t in views.VIEW_TOPICS} | {topics.DIAGNOSTICS.name}
RUN_S = 4.0


def _start_live(env: dict[str, str], *args: str) -> tuple[subprocess.Popen[str], str]:
    """``eh-live --port 0 ARGS`` and its URL (from its first stdout line)."""
    proc = subprocess.Popen(
        [str(BIN / "eh-live"), "--port", "0", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if not line.startswith("eh-live: serving ws://"):
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"eh-live did not start: {line!r} {err}")
    return proc, line.split()[-1]


def _stop_live(proc: subprocess.Popen[str], ends_itself: bool = False) -> dict[str, Any]:
    """SIGINT (``ends_itself``: none, it exits at the bag's end), exit status 0, and the summary line."""
    if ends_itself:
        proc.wait(timeout=30)
    elif proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    return dict(json.loads(out.strip().splitlines()[-1]))


@dataclass
class BagData:
    """The 1 kHz samples of a bag by stamp, and its recorded views."""

    samples: dict[int, tuple[float, ...]]
    """joint_states stamp [ns] -> (r, x1, e, u, x4, x3), where all five topics have that stamp."""
    commands: dict[int, list[float]]
    views: dict[str, list[bytes]]


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def read_bag(folder: Path) -> BagData:
    values: dict[str, dict[int, float]] = {k: {} for k in ("r", "x1", "x4", "x3")}
    commands: dict[int, list[float]] = {}
    recorded: dict[str, list[bytes]] = {}
    names = {t.resolve(NS): t.name for t in topics.ALL_TOPICS}
    for part in sorted(folder.glob("*.mcap")):
        with part.open("rb") as handle:
            for _, channel, message in make_reader(handle).iter_messages(log_time_order=True):
                topic = names.get(channel.topic)
                if channel.topic in VIEW_NAMES:
                    recorded.setdefault(channel.topic, []).append(message.data)
                if topic == topics.LOAD_PRESSURE.name:
                    p = cdr.decode_fluid_pressure(message.data)
                    values["x3"][_stamp_ns(p)] = p.fluid_pressure
                elif topic in (topics.JOINT_STATES.name, topics.REFERENCE.name, topics.SPOOL.name):
                    js = cdr.decode_joint_state(message.data)
                    key = {"joint_states": "x1", "reference": "r", "spool": "x4"}[topic]
                    values[key][_stamp_ns(js)] = js.position[0]
                elif topic == topics.SERVOVALVE_COMMAND.name:
                    js = cdr.decode_joint_state(message.data)
                    commands.setdefault(_stamp_ns(js), []).append(js.effort[0])
    samples: dict[int, tuple[float, ...]] = {}
    for stamp, x1 in values["x1"].items():
        if stamp in values["r"] and stamp in values["x4"] and stamp in values["x3"] and stamp in commands:
            r = values["r"][stamp]
            samples[stamp] = (r, x1, x1 - r, commands[stamp][-1], values["x4"][stamp], values["x3"][stamp])
    return BagData(samples, commands, recorded)


def _seconds(stamp_ns: int) -> float:
    """A stamp as the controller holds it (eh_msgs_py.conversions: sec + nanosec * 1e-9)."""
    return stamp_ns // 1_000_000_000 + (stamp_ns % 1_000_000_000) * 1e-9


def check_envelopes(received: dict[str, list[Any]], bag: BagData) -> int:
    """Every received envelope against the bag's 1 kHz samples of its window; the windows checked."""
    by_window: dict[int, list[tuple[int, tuple[float, ...]]]] = {}
    for stamp, sample in sorted(bag.samples.items()):
        by_window.setdefault(views.window_of(_seconds(stamp)), []).append((stamp, sample))
    checked = 0
    for topic in views.ENVELOPE_TOPICS:
        signals = views.SIGNALS[topic.name]
        columns = [views.ALL_SIGNALS.index(s) for s in signals]
        messages = received[topic.resolve(NS)]
        assert messages, f"no {topic.name} received"
        for msg in messages:
            assert tuple(msg.name) == views.entry_names(topic)
            stamp = _stamp_ns(msg)
            window = by_window.get(views.window_of(_seconds(stamp)))
            assert window is not None, f"{topic.name} at {stamp}: no 1 kHz sample of its window in the bag"
            assert window[-1][0] == stamp, (
                f"{topic.name}: stamped {stamp}, its window's last sample {window[-1][0]}"
            )
            rows = [[sample[c] for c in columns] for _, sample in window]
            low, high, last = views.envelope_of(rows)
            expected = [v for triple in zip(low, high, last, strict=True) for v in triple] + [
                float(len(rows))
            ]
            assert list(msg.position) == expected, (
                f"{topic.name} at {stamp}: {list(msg.position)} != {expected}"
            )
            checked += 1
    return checked


@dataclass
class Run:
    bag: Path
    live: dict[str, list[Any]]
    live_summary: dict[str, Any]
    client: FoxgloveClient
    idle: FoxgloveClient
    """Connected, subscribed to nothing."""
    unknown: FoxgloveClient
    """Subscribed to a channel id never advertised."""
    slow: FoxgloveClient
    """Subscribed to every channel, a 4 KiB receive buffer, reads only after the run."""
    handshake: bytes
    """The server's answer to the client that disconnected in the middle of a frame."""


SLOW_BACKLOG = 64
"""eh-live's queue per client when playing a bag to a slow client (--backlog)."""


@pytest.fixture(scope="module")
def realtime_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Run]:
    """A 4 s real-time run (composed, recorded) with eh-live relaying its views to a client."""
    tmp = tmp_path_factory.mktemp("live")
    with lease_domain() as lease:
        env = local_ros_env(lease.domain_id, force=True)
        live, url = _start_live(env, "--namespace", NS)
        loop: subprocess.Popen[str] | None = None
        try:
            # Bad clients first: one that subscribes to nothing, one that asks for an unknown channel,
            # one that disconnects in the middle of a frame, one that subscribes to all and never reads.
            idle = FoxgloveClient.open(url)
            unknown = FoxgloveClient.open(url)
            unknown.wait_channels(VIEW_NAMES)
            unknown.subscribe_unknown(99999)
            handshake = disconnect_mid_message(url)
            slow = FoxgloveClient.open(url, receive_buffer=4096)
            slow.wait_channels(VIEW_NAMES)
            slow.subscribe(list(slow.channels))
            client = FoxgloveClient.open(url)
            client.wait_channels(VIEW_NAMES)
            client.subscribe(list(client.channels))
            bag = tmp / "bag"
            loop = subprocess.Popen(
                [
                    str(BIN / "eh-bringup"),
                    "run",
                    "--mode",
                    "realtime",
                    "--duration",
                    str(RUN_S),
                    "--quiet",
                    "--bag",
                    str(bag),
                    "--run-dir",
                    str(tmp / "run"),
                ],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            deadline = time.monotonic() + 240
            while loop.poll() is None and time.monotonic() < deadline:
                client.read_for(0.5)
            assert loop.poll() is not None, "the loop did not end"
            output = loop.communicate()[0]
            assert loop.returncode == 0, output
            client.read_for(1.0)
            unknown.read_for(0.5)
            slow.read_for(3.0)
            summary = _stop_live(live)
            received: dict[str, list[Any]] = {}
            for r in client.received:
                received.setdefault(r.topic, []).append(r.message)
            yield Run(bag, received, summary, client, idle, unknown, slow, handshake)
            for c in (client, idle, unknown, slow):
                c.close()
        finally:
            for proc in (loop, live):
                if proc is not None and proc.poll() is None:
                    proc.kill()
                    proc.communicate()


@pytest.mark.ros
@pytest.mark.slow
def test_live_views_of_a_running_loop_are_the_envelopes_of_its_1khz_data(realtime_run: Run) -> None:
    bag = read_bag(realtime_run.bag)
    assert len(bag.samples) > 0.8 * RUN_S * 1000, "the bag lacks the 1 kHz data"
    checked = check_envelopes(realtime_run.live, bag)
    # 100 Hz of three views: at least a second of each came through live (start-up takes part of the run).
    assert checked >= 3 * 100, checked
    state = realtime_run.live[views.STATE.resolve(NS)]
    assert state, "no view/state"
    values = {kv.key: kv.value for kv in state[-1].status[0].values}
    assert list(values)[: len(views.STATE_KEYS)] == list(views.STATE_KEYS)
    watchdog = {kv.value for msg in state for kv in msg.status[0].values if kv.key == "watchdog"}
    assert "running" in watchdog, watchdog
    lifecycle = {kv.value for msg in state for kv in msg.status[0].values if kv.key == "lifecycle"}
    assert "active" in lifecycle, lifecycle
    loop = realtime_run.live[views.LOOP.resolve(NS)]
    assert loop
    assert tuple(loop[-1].name) == views.LOOP_KEYS
    assert realtime_run.live[topics.DIAGNOSTICS.name], "no /diagnostics relayed"
    summary = realtime_run.live_summary["eh_live"]
    assert summary["subscriptions"] == 2 * len(VIEW_NAMES)  # the good client and the slow one
    assert summary["received"][views.TRACKING.resolve(NS)] >= len(
        realtime_run.live[views.TRACKING.resolve(NS)]
    )


@pytest.mark.ros
@pytest.mark.slow
def test_live_bad_clients_change_nothing_in_the_loop_and_a_slow_one_loses_counted_messages(
    realtime_run: Run,
) -> None:
    assert realtime_run.handshake.startswith(b"HTTP/1.1 101"), realtime_run.handshake[:80]
    assert not realtime_run.idle.received
    assert any(s["level"] == 2 and "99999" in s["message"] for s in realtime_run.unknown.statuses), (
        realtime_run.unknown.statuses
    )
    assert not realtime_run.unknown.received
    # The loop lost none: every 10 ms window of its 1 kHz data has its view in the bag (the recorder
    # takes the controller's publications in the container, whatever eh-live and its clients do).
    bag = read_bag(realtime_run.bag)
    windows = {views.window_of(_seconds(stamp)) for stamp in bag.samples}
    windows.discard(max(windows))  # the last window stays open: no later sample closed it
    for topic in views.ENVELOPE_TOPICS:
        recorded = {
            views.window_of(_seconds(_stamp_ns(cdr.decode_joint_state(d))))
            for d in bag.views[topic.resolve(NS)]
        }
        assert recorded == windows, (
            topic.name,
            sorted(windows - recorded)[:5],
            sorted(recorded - windows)[:5],
        )
    # The good client got every view eh-live took from DDS, the slow one beside it notwithstanding.
    tracking = views.TRACKING.resolve(NS)
    assert len(realtime_run.live[tracking]) == realtime_run.live_summary["eh_live"]["received"][tracking]


def test_live_a_slow_client_loses_counted_messages_the_others_none(tmp_path: Path) -> None:
    """A bag played with every 1 kHz topic to a client that does not read: its queue overflows, eh-live
    counts it and plays on; a client beside it that reads gets the views complete."""
    bag = _reference_bag()
    live, url = _start_live(
        dict(os.environ),
        "--bag",
        str(bag),
        "--all",
        "--speed",
        "2",
        "--backlog",
        str(SLOW_BACKLOG),
        "--exit-at-end",
    )
    try:
        slow = FoxgloveClient.open(url, receive_buffer=4096)
        slow.wait_channels({topics.JOINT_STATES.resolve(NS), views.TRACKING.resolve(NS)})
        slow.subscribe(list(slow.channels))
        deadline = time.monotonic() + 120
        while live.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)  # not reading
        slow.read_for(3.0, until=lambda c: c.closed)
        summary = _stop_live(live, ends_itself=True)
    finally:
        if live.poll() is None:
            live.kill()
            live.communicate()
    played = summary["played"]
    assert len(slow.received) < played, (len(slow.received), played)
    assert summary["eh_live"]["slow_client_episodes"] >= 1, summary


def test_live_derives_the_views_of_a_bag_recorded_without_them() -> None:
    """bags/reference has only the 1 kHz topics: eh-live --bag derives the views with the controller's
    decimator, and they are the envelopes of the bag's data."""
    bag = _reference_bag()
    live, url = _start_live(dict(os.environ), "--bag", str(bag), "--speed", "8", "--exit-at-end")
    try:
        client = FoxgloveClient.open(url)
        client.wait_channels({t.resolve(NS) for t in views.ENVELOPE_TOPICS})
        client.subscribe(list(client.channels))
        client.read_for(60.0, until=lambda c: c.closed)
        _stop_live(live, ends_itself=True)
    finally:
        if live.poll() is None:
            live.kill()
            live.communicate()
    data = read_bag(bag)
    received: dict[str, list[Any]] = {}
    for r in client.received:
        received.setdefault(r.topic, []).append(r.message)
    checked = check_envelopes(received, data)
    windows = {views.window_of(_seconds(stamp)) for stamp in data.samples}
    assert checked == 3 * len(windows), (checked, len(windows))


def _reference_bag() -> Path:
    bag = Path(__file__).resolve().parents[2] / "bags" / "reference"
    assert bag.is_dir(), bag
    return bag


@pytest.mark.ros
@pytest.mark.slow
def test_live_plays_the_bag_with_its_envelopes(realtime_run: Run) -> None:
    bag = read_bag(realtime_run.bag)
    env = dict(os.environ)
    live, url = _start_live(env, "--bag", str(realtime_run.bag), "--speed", "4", "--exit-at-end")
    try:
        client = FoxgloveClient.open(url)
        assert {"playbackControl", "time"} <= set(client.server_info["capabilities"])
        assert "dataStartTime" in client.server_info
        assert "dataEndTime" in client.server_info
        client.wait_channels(VIEW_NAMES)
        client.subscribe(list(client.channels))
        client.read_for(60.0, until=lambda c: c.closed)
        summary = _stop_live(live, ends_itself=True)
    finally:
        if live.poll() is None:
            live.kill()
            live.communicate()
    received: dict[str, list[Any]] = {}
    for r in client.received:
        received.setdefault(r.topic, []).append(r)
    # Everything the bag holds of the views, in order, the same bytes.
    for topic, recorded in bag.views.items():
        assert [r.payload for r in received[topic]] == recorded, topic
    assert summary["played"] == sum(len(v) for v in bag.views.values())
    checked = check_envelopes({t: [r.message for r in rs] for t, rs in received.items()}, bag)
    assert checked == sum(len(bag.views[t.resolve(NS)]) for t in views.ENVELOPE_TOPICS)
    # The client saw the playback's time (binary op 2) and its end state (op 5).
    assert client.binary_ops.get(2, 0) > 0, client.binary_ops
    assert client.binary_ops.get(5, 0) > 0, client.binary_ops


def test_live_shipped_layout_is_the_generated_one_and_names_existing_entries() -> None:
    assert shipped_layout().read_text(encoding="utf-8") == layout_json(NS)
    text = build_layout(NS).to_json()
    for series in (s for plot in PLOTS.values() for s in plot):
        index = views.entry_index(series.topic, series.signal, series.stat)
        assert views.entry_names(series.topic)[index] == f"{series.signal}.{series.stat}"
        assert series.path(NS) in text
    for key in views.STATE_KEYS:
        assert json.dumps(state_path(NS, key))[1:-1] in text
    assert '"topicToRender":"/diagnostics"' in text


def test_live_help_and_bad_bag() -> None:
    out = subprocess.run([str(BIN / "eh-live"), "--help"], capture_output=True, text=True, check=True).stdout
    for option in ("--port", "--host", "--bag", "--namespace", "--speed", "127.0.0.1", "8765"):
        assert option in out
    bad = subprocess.run(
        [str(BIN / "eh-live"), "--bag", "/nonexistent/bag"], capture_output=True, text=True, check=False
    )
    assert bad.returncode == 2
    assert "no such bag" in bad.stderr


def test_views_decimator_keeps_every_spike_and_counts_samples() -> None:
    decimator = views.ViewDecimator()
    closed: list[list[tuple[topics.Topic, bytes]]] = []
    base = 1_797_000_000.0
    for k in range(35):
        spike = 5.0 if k == 13 else 0.0
        out = decimator.add(base + k * 0.001 + 1e-4, 0.0, spike, -spike, 0.0, float(k))
        if out is not None:
            closed.append(out)
    assert len(closed) == 3  # windows 0-9, 10-19, 20-29 closed; 30-34 open
    second = {t.name: cdr.decode_joint_state(data) for t, data in closed[1]}
    tracking = second[views.TRACKING.name]
    assert tracking.position[views.entry_index(views.TRACKING, "x1", "max")] == 5.0
    assert tracking.position[views.entry_index(views.TRACKING, "e", "max")] == 5.0
    assert tracking.position[views.entry_index(views.TRACKING, "x1", "last")] == 0.0
    valve = second[views.VALVE.name]
    assert valve.position[views.entry_index(views.VALVE, "u", "min")] == -5.0
    pressure = second[views.PRESSURE.name]
    assert list(pressure.position) == [10.0, 19.0, 19.0, 10.0]
    assert math.isclose(
        tracking.header.stamp.sec + tracking.header.stamp.nanosec * 1e-9, base + 0.0191, abs_tol=1e-6
    )
