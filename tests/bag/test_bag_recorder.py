"""The recorder node end to end: real processes, real DDS (loopback, a leased domain).

A synthetic publisher process (:mod:`eh_bag.loadgen`) sends every contract
topic; the recorder writes the bag; the bag is then read back with rosbags'
AnyReader and, independently, with the mcap reader and the mcap-ros2
decoder, and the counts are compared with what was published.
"""

from __future__ import annotations

import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability

from eh_bag import cli
from eh_bringup.processes import ManagedProcess, ProcessGroup, ros_argv, write_params_file
from eh_msgs_py import topics as contract

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RATE_HZ = 500.0


def start_recorder(group: ProcessGroup, tmp_path: Path, bag: Path, **params: Any) -> ManagedProcess:
    # SCHED_FIFO where permitted (ignored elsewhere): on a loaded machine a starved recorder loses
    # samples that the publishers' 10-deep history no longer holds; that is the benchmark's subject.
    values = {"output": str(bag), "record_clock": True, "fifo_priority": 10, **params}
    params_file = write_params_file(tmp_path / "recorder.yaml", {"recorder_node": values})
    return group.start("recorder", ros_argv("recorder_node", [params_file]))


def start_loadgen(group: ProcessGroup, duration: float, rate: float = RATE_HZ) -> ManagedProcess:
    argv = [sys.executable, "-m", "eh_bag.loadgen", "--rate", str(rate), "--duration", str(duration)]
    return group.start("loadgen", argv)


def published(loadgen: ManagedProcess, timeout: float) -> dict[str, int]:
    """Wait for the publisher to finish; the counts it printed."""
    loadgen.popen.wait(timeout=timeout)
    assert loadgen.popen.returncode == 0, loadgen.log_text()
    line = [x for x in loadgen.log_text().splitlines() if x.startswith("{")][-1]
    counts: dict[str, int] = json.loads(line)["published"]
    return counts


def mcap_decoded(bag: Path) -> dict[str, list[Any]]:
    """Every message of every part, decoded by mcap_ros2, by topic (independent of rosbags)."""
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out: dict[str, list[Any]] = {}
    for name in info["relative_file_paths"]:
        with (bag / name).open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_summary() is not None, f"{name} has no summary"
            for _, channel, message, decoded in reader.iter_decoded_messages():
                out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def stamp_ticks(decoded: list[Any], topic: str) -> list[int]:
    """The publisher's message numbers k (stamp = k / rate) of one topic's decoded messages."""
    stamps = [m.clock if topic == contract.CLOCK.name else m.header.stamp for _, m in decoded]
    return [round((s.sec + s.nanosec * 1e-9) * RATE_HZ) for s in stamps]


def test_recorded_bag_matches_what_was_published(ros_processes: ProcessGroup, tmp_path: Path) -> None:
    bag = tmp_path / "bags" / "run"
    recorder = start_recorder(ros_processes, tmp_path, bag, split_duration_s=1.0)
    counts = published(start_loadgen(ros_processes, duration=2.5), timeout=120)
    assert recorder.stop() == 0, recorder.log_text()
    assert set(counts) == {t.resolve() for t in contract.ALL_TOPICS}
    assert all(n == 2.5 * RATE_HZ for n in counts.values())

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    parts = info["relative_file_paths"]
    assert len(parts) >= 2
    assert parts == [f"run_{i}.mcap" for i in range(len(parts))]
    assert info["storage_identifier"] == "mcap"

    with AnyReader([bag]) as reader:
        recorded = Counter(c.topic for c, _, _ in reader.messages())
        for connection in reader.connections:
            if connection.topic not in counts:
                continue  # declared, none published here (the views, the e-stop)
            declared = next(t for t in contract.RECORDED_TOPICS if t.resolve() == connection.topic)
            assert connection.msgtype == declared.type_name
            offered = connection.ext.offered_qos_profiles  # type: ignore[union-attr]
            assert offered, f"no offered QoS recorded for {connection.topic}"
            assert offered[0].reliability == QosReliability.RELIABLE
    assert dict(recorded) == counts

    decoded = mcap_decoded(bag)
    assert {topic: len(messages) for topic, messages in decoded.items()} == counts
    for topic, messages in decoded.items():
        assert sorted(stamp_ticks(messages, topic)) == list(range(counts[topic])), topic
    joint = decoded["/eh/joint_states"][0][1]
    assert list(joint.name) == [contract.PISTON_JOINT]


def test_sigkill_then_recover_loses_at_most_the_last_second(
    ros_processes: ProcessGroup, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "bags" / "killed"
    recorder = start_recorder(ros_processes, tmp_path, bag)
    loadgen = start_loadgen(ros_processes, duration=8.0)
    part = bag / "killed_0.mcap"
    deadline = time.monotonic() + 60
    while not (part.exists() and part.stat().st_size > 50_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.5)
    killed_at = time.time_ns()
    recorder.kill()
    published(loadgen, timeout=120)

    assert cli.main(["--no-progress", "info", str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "eh-bag recover" in err[0]
    assert cli.main(["--no-progress", "recover", str(bag)]) == 0

    with AnyReader([bag]) as reader:
        log_times = [t for _, t, _ in reader.messages()]
        rosbags_counts = {c.topic: c.msgcount for c in reader.connections}
    decoded = mcap_decoded(bag)
    assert {topic: len(m) for topic, m in decoded.items()} == rosbags_counts
    assert len(log_times) == sum(rosbags_counts.values())
    assert max(log_times) >= killed_at - 1_000_000_000, (max(log_times) - killed_at) / 1e9
    for topic, messages in decoded.items():
        ticks = sorted(stamp_ticks(messages, topic))
        assert ticks == list(range(len(ticks))), f"{topic}: a hole, not just a lost tail"


def test_recorder_never_overwrites_a_bag(ros_processes: ProcessGroup, tmp_path: Path) -> None:
    bag = tmp_path / "bags" / "taken"
    bag.mkdir(parents=True)
    (bag / "metadata.yaml").write_text("precious\n")
    recorder = start_recorder(ros_processes, tmp_path, bag)
    recorder.popen.wait(timeout=60)
    assert recorder.popen.returncode == 1
    assert "exists already, not overwriting" in recorder.log_text()
    assert (bag / "metadata.yaml").read_text() == "precious\n"
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml"]
