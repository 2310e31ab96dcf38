"""eh-bag without ROS: storage (splits, recovery), info, report, replay and bad-input errors.

Bags here are written with :class:`eh_bag.storage.BagWriter` from messages
serialized by rosbags, as the recorder would write what the nodes publish.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from eh_bag import cli
from eh_bag.align import CSV_COLUMNS
from eh_bag.storage import (
    BagExistsError,
    BagWriter,
    TopicInfo,
    WriterOptions,
    message_definition,
    recover_bag,
)
from eh_msgs_py import diagnostics as diag
from eh_msgs_py import topics as contract

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types
PERIOD_NS = 1_000_000
EPOCH_NS = 1_700_000_000 * 1_000_000_000
ROS_TIME_NS = 1_797_345_669 * 1_000_000_000 + 123_456_789
"""An epoch-like header stamp, as a real-time bag's ROS-time stamps are."""


def _header(stamp_ns: int) -> Any:
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=""
    )


def _joint(
    stamp_ns: int,
    names: Sequence[str],
    position: Sequence[float] = (),
    velocity: Sequence[float] = (),
    effort: Sequence[float] = (),
) -> bytes:
    msg = T["sensor_msgs/msg/JointState"](
        header=_header(stamp_ns),
        name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64),
    )
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _pressure(stamp_ns: int, value: float) -> bytes:
    msg = T["sensor_msgs/msg/FluidPressure"](header=_header(stamp_ns), fluid_pressure=value, variance=0.0)
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/FluidPressure"))


def _diagnostics(stamp_ns: int, level: int, message: str, values: dict[str, str]) -> bytes:
    status = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level,
        name=diag.CONTROLLER_STATUS,
        message=message,
        hardware_id="",
        values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values.items()],
    )
    msg = T["diagnostic_msgs/msg/DiagnosticArray"](header=_header(stamp_ns), status=[status])
    return bytes(TYPESTORE.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))


class Recording:
    """Write a bag the way the recorder would, topic by topic (receive time = stamp + epoch)."""

    def __init__(self, path: Path, options: WriterOptions | None = None) -> None:
        self.writer = BagWriter(path, options)
        self.index: dict[str, int] = {}

    def put(self, topic: contract.Topic, stamp_ns: int, data: bytes, log_offset_ns: int = 0) -> None:
        name = topic.resolve()
        if name not in self.index:
            self.index[name] = self.writer.add_topic(
                TopicInfo(name, topic.type_name, (), message_definition(topic.type_name)[1])
            )
        self.writer.write(self.index[name], EPOCH_NS + stamp_ns + log_offset_ns, data)

    def close(self) -> None:
        self.writer.close()


Row = tuple[float, ...]


def write_run(
    path: Path,
    rows: Sequence[Row],
    *,
    skip: Sequence[contract.Topic] = (),
    controller: str = "bcsm-hinf/tuned",
    spool_velocity: bool = True,
    gap_at: int | None = None,
    options: WriterOptions | None = None,
    mode: str = "lockstep",
    stamp_offset_ns: int = 0,
) -> Path:
    """A run: rows (t, r, r_d1..r_d4, x1..x5, u) as the nodes publish them, stamped t.

    ``mode`` is what the controller's /diagnostics say; ``stamp_offset_ns`` is added to every header
    stamp (not to the receive times): a real-time bag's ROS-time stamps are epoch-like (1.8e9 s).
    """
    rec = Recording(path, options)
    gap_ns = 0
    for k, row in enumerate(rows):
        t, r, d1, d2, d3, d4, x1, x2, x3, x4, x5, u = row
        if k == gap_at:
            gap_ns = 500 * PERIOD_NS
        log_ns = round(t * 1e9)
        ns = log_ns + stamp_offset_ns
        messages = {
            contract.JOINT_STATES: _joint(ns, [contract.PISTON_JOINT], [x1], [x2]),
            contract.LOAD_PRESSURE: _pressure(ns, x3),
            contract.SPOOL: _joint(ns, [contract.SPOOL_JOINT], [x4], [x5] if spool_velocity else []),
            contract.REFERENCE: _joint(ns, contract.REFERENCE_NAMES, [r, d1, d2, d3, d4]),
            contract.SERVOVALVE_COMMAND: _joint(ns, [contract.SERVOVALVE_JOINT], effort=[u]),
        }
        for topic, data in messages.items():
            if topic not in skip:
                rec.put(topic, log_ns, data, gap_ns)
        if contract.DIAGNOSTICS not in skip and k % 100 == 0:
            values = {
                diag.KEY_MODE: mode,
                "controller": controller,
                "u_max": "0.02",
                diag.KEY_PERIOD_MEAN: repr(1e-3),
                diag.KEY_COMPUTE_MEAN: repr(2e-5),
                diag.KEY_MISSED: "0",
                diag.KEY_TICKS_TOTAL: str(k),
            }
            level, message = (
                (diag.ERROR, "safe command: joint_states stale") if k == 200 else (diag.OK, "tracking")
            )
            rec.put(contract.DIAGNOSTICS, log_ns, _diagnostics(ns, level, message, values), gap_ns)
    rec.close()
    return path


def simple_rows(n: int = 400) -> list[Row]:
    """A made-up run: r a slow sine, x1 = r + 1e-4, constant command."""
    rows: list[Row] = []
    for k in range(n):
        t = k * 1e-3
        r = 0.01 * math.sin(t)
        rows.append((t, r, 0.01 * math.cos(t), 0.0, 0.0, 0.0, r + 1e-4, 0.0, 1e5, 1e-5, 0.001, 0.002))
    return rows


def closed_loop_rows(duration: float = 0.6) -> list[Row]:
    """An offline closed loop of the real controller core and simulation plant (what lockstep runs)."""
    from eh_bringup.closed_loop import run
    from eh_controller.core.registry import make_controller
    from eh_msgs_py.config import config_file
    from eh_msgs_py.params import load_yaml
    from eh_plant_sim.core import SimulationPlant
    from eh_plant_sim.core.parameters import load_simulation_config
    from eh_reference.core import ReferenceConfig, make_reference

    plant = SimulationPlant(load_simulation_config())
    config = load_yaml(ReferenceConfig, config_file("eh_reference", "reference.yaml"))
    reference = make_reference(config, start_position=float(plant.state[0]), start_time=plant.time)
    trace = run(plant, reference, make_controller("bcsm-hinf", "tuned"), duration, progress=False)
    return [tuple(float(v) for v in row) for row in trace.table()]


def eh_bag(args: Sequence[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(["--no-progress", *args])
    out, err = capsys.readouterr()
    return code, out, err


# --- storage ------------------------------------------------------------------


def test_bag_writer_refuses_an_existing_folder(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "keep.txt").write_text("mine")
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(tmp_path / "bag")
    assert (tmp_path / "bag" / "keep.txt").read_text() == "mine"


def test_split_by_size_names_parts_like_rosbag2_and_lists_them(tmp_path: Path) -> None:
    options = WriterOptions(split_size_bytes=20_000, chunk_size=4_000, compression="none")
    bag = write_run(tmp_path / "run", simple_rows(600), options=options)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    parts = info["relative_file_paths"]
    assert len(parts) > 2
    assert parts == [f"run_{i}.mcap" for i in range(len(parts))]
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(parts)
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"]
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == info["message_count"]
    assert counts["/eh/joint_states"] == 600


def test_split_by_duration(tmp_path: Path) -> None:
    bag = write_run(tmp_path / "run", simple_rows(1000), options=WriterOptions(split_duration_s=0.25))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(info["files"]) == 4
    assert all(f["duration"]["nanoseconds"] < 0.25e9 for f in info["files"])


def _unfinished_copy(source: Path, target: Path, keep_bytes: int | None = None) -> Path:
    """A bag as a killed recorder leaves it: parts without summary (cut to ``keep_bytes``)."""
    shutil.copytree(source, target)
    for part in target.glob("*.mcap"):
        data = part.read_bytes()
        part.write_bytes(data[: keep_bytes if keep_bytes is not None else len(data) - 200])
    return target


def _messages_in_complete_chunks(part: Path, cut: int) -> int:
    """Messages of the chunks of a finished ``part`` that lie wholly before byte ``cut``."""
    with part.open("rb") as stream:
        summary = make_reader(stream).get_summary()
        assert summary is not None
        complete = 0
        for index in summary.chunk_indexes:
            if index.chunk_start_offset + index.chunk_length <= cut:
                stream.seek(index.chunk_start_offset)
                chunk = next(iter(StreamReader(stream, skip_magic=True, emit_chunks=True).records))
                assert isinstance(chunk, Chunk)
                complete += sum(isinstance(r, Message) for r in breakup_chunk(chunk))
    return complete


def test_recover_keeps_every_complete_chunk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_run(tmp_path / "run", simple_rows(500), options=WriterOptions(chunk_size=8_000))
    part = bag / "run_0.mcap"
    cut = part.stat().st_size // 2
    expected = _messages_in_complete_chunks(part, cut)
    assert 0 < expected < 500 * 5
    broken = _unfinished_copy(bag, tmp_path / "broken", keep_bytes=cut)
    code, out, err = eh_bag(["recover", str(broken)], capsys)
    assert code == 0, err
    assert "rewritten" in out
    with AnyReader([broken]) as reader:
        assert sum(1 for _ in reader.messages()) == expected == reader.message_count
    with (broken / "run_0.mcap").open("rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert len(decoded) == expected
    info = yaml.safe_load((broken / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == expected
    assert sum(t["message_count"] for t in info["topics_with_message_count"]) == expected
    assert recover_bag(broken)[0].rewritten is False  # a second pass finds it intact


# --- bad input ----------------------------------------------------------------


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    good = write_run(tmp_path / "good", simple_rows(300))
    cases: dict[str, tuple[Path, str]] = {"missing": (tmp_path / "nope", "no such bag")}
    (tmp_path / "empty").mkdir()
    cases["no metadata"] = (tmp_path / "empty", "metadata.yaml: missing")
    garbage = shutil.copytree(good, tmp_path / "garbage")
    (garbage / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    cases["corrupt metadata"] = (garbage, "corrupt metadata")
    truncated = _unfinished_copy(good, tmp_path / "truncated", keep_bytes=3000)
    cases["truncated"] = (truncated, "eh-bag recover")
    lost = shutil.copytree(good, tmp_path / "lost")
    (lost / "good_0.mcap").unlink()
    cases["missing part"] = (lost, "missing")
    mangled = shutil.copytree(good, tmp_path / "mangled")
    part = mangled / "good_0.mcap"
    data = bytearray(part.read_bytes())
    middle = len(data) // 8  # inside the (first) chunk of messages
    data[middle : middle + 400] = bytes(range(200)) * 2
    part.write_bytes(bytes(data))
    cases["corrupt part"] = (mangled, "mangled")
    unknown = tmp_path / "unknown"
    unknown.mkdir()
    with (unknown / "unknown_0.mcap").open("wb") as stream:
        writer = McapWriter(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("eh_fake/msg/Nope", "ros2msg", b"float64 x\n!!! not a field")
        channel = writer.register_channel("/eh/joint_states", "cdr", schema, {"offered_qos_profiles": ""})
        writer.add_message(channel, 1, b"\x00\x01\x00\x00" + bytes(8), 1)
        writer.finish()
    recover_bag(unknown)
    cases["unknown type"] = (unknown, "eh_fake/msg/Nope")
    return cases


@pytest.mark.parametrize("command", ["info", "report", "replay"])
def test_bad_bags_give_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    for case, (path, expected) in _bad_inputs(tmp_path).items():
        code, out, err = eh_bag([command, str(path)], capsys)
        assert code == 2, (case, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (case, err)
        assert lines[0].startswith("eh-bag: error: "), (case, err)
        assert str(path) in lines[0], (case, err)
        assert expected in lines[0], (case, err)


def test_unknown_controller_and_bad_override_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_run(tmp_path / "run", simple_rows(50))
    for args, expected in (
        (["--controller", "nonsense"], "nonsense"),
        (["--set", "u_max"], "NAME=VALUE"),
        (["--set", "no.such.parameter=1"], "no.such.parameter"),
    ):
        code, _, err = eh_bag(["replay", str(bag), *args], capsys)
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1, err
        assert expected in err, err


# --- info and report ----------------------------------------------------------


def test_info_counts_rates_and_gaps(tmp_path: Path) -> None:
    from eh_bag.info import bag_info

    bag = write_run(tmp_path / "run", simple_rows(1000), gap_at=600)
    info = bag_info(bag, progress=False)
    topics = {t["name"]: t for t in info["topics"]}
    assert set(topics) == {t.resolve() for t in contract.ALL_TOPICS if t is not contract.CLOCK}
    joint = topics["/eh/joint_states"]
    assert joint["count"] == 1000
    assert joint["type_name"] == "sensor_msgs/msg/JointState"
    assert joint["gaps"] == 1
    assert joint["longest_gap_s"] == pytest.approx(0.501, abs=1e-6)
    assert joint["longest_gap_at_s"] == pytest.approx(0.599, abs=1e-6)
    # 999 intervals over 0.999 s + the 0.5 s gap
    assert joint["rate_hz"] == pytest.approx(999 / 1.499, rel=1e-6)


def test_report_metrics_csv_figures_and_events(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = closed_loop_rows(2.5)
    bag = write_run(tmp_path / "run", rows)
    code, out, err = eh_bag(["report", str(bag), "--out", str(tmp_path / "out")], capsys)
    assert code == 0, err
    from eh_bag.metrics import tracking_metrics
    from eh_bringup.closed_loop import CSV_COLUMNS as SIM_COLUMNS

    assert CSV_COLUMNS == SIM_COLUMNS
    table = np.loadtxt(tmp_path / "out" / "trace.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "out" / "trace.csv").read_text().splitlines()[0]
    assert header == ",".join(SIM_COLUMNS)
    np.testing.assert_allclose(table, np.asarray(rows), rtol=1e-11, atol=1e-15)
    expected = tracking_metrics(table[:, 0], table[:, 1], table[:, 6], table[:, 11], 1e-3, u_max=0.02)
    report = yaml.safe_load((tmp_path / "out" / "report.json").read_text())
    assert report["metrics"] == pytest.approx(expected)
    assert f"rms error {expected['rms_error_m'] * 1e3:.4f} mm" in out
    assert [e["level"] for e in report["watchdog_events"]] == ["OK", "ERROR", "OK"]
    assert report["loop_timing"][diag.KEY_PERIOD_MEAN]["median"] == pytest.approx(1e-3)
    for name in ("tracking", "error", "control", "spool_pressure"):
        assert (tmp_path / "out" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_report_names_missing_topics_and_computes_the_rest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_run(
        tmp_path / "run",
        simple_rows(2500),
        skip=(contract.DIAGNOSTICS, contract.LOAD_PRESSURE),
        spool_velocity=False,
    )
    code, out, err = eh_bag(["report", str(bag), "--out", str(tmp_path / "out")], capsys)
    assert code == 0, err
    assert "missing topics: /eh/load_pressure, /diagnostics" in out
    assert "rms error 0.1000 mm" in out
    assert "loop timing: no controller status" in out
    table = np.loadtxt(tmp_path / "out" / "trace.csv", delimiter=",", skiprows=1)
    assert np.isnan(table[:, 8]).all()  # x3: load_pressure missing
    assert np.isnan(table[:, 10]).all()  # x5: the spool topic carries no velocity
    assert np.isfinite(table[:, 9]).all()


def test_report_without_commands_says_why(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_run(tmp_path / "run", simple_rows(100), skip=(contract.SERVOVALVE_COMMAND,))
    code, out, _ = eh_bag(["report", str(bag), "--no-files"], capsys)
    assert code == 0
    assert "no tracking metrics: no /eh/servovalve_command messages" in out


def test_wrong_type_on_a_contract_topic_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = Recording(tmp_path / "run")
    wrong = contract.Topic("joint_states", "sensor_msgs/msg/FluidPressure", 1000.0, "x", "wrong type")
    for k in range(10):
        rec.put(wrong, k * PERIOD_NS, _pressure(k * PERIOD_NS, 1.0))
        rec.put(
            contract.SERVOVALVE_COMMAND, k * PERIOD_NS, _joint(k * PERIOD_NS, ["servovalve"], effort=[0.0])
        )
    rec.close()
    code, out, _ = eh_bag(["report", str(tmp_path / "run"), "--no-files"], capsys)
    assert code == 0
    assert "/eh/joint_states: type sensor_msgs/msg/FluidPressure, expected sensor_msgs/msg/JointState" in out


def _near_zero_and_epoch_outputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], commands: Sequence[Sequence[str]]
) -> dict[str, list[str]]:
    """The printed lines of each eh-bag command (BAG and OUT for the paths) on the same real-time run
    stamped from 0 and from an epoch-like ROS time (1.8e9 s, as real-time bags are since the stamps
    are ROS time), by "near_zero" and "epoch"."""
    rows = closed_loop_rows(2.5)
    printed: dict[str, list[str]] = {}
    for name, offset in (("near_zero", 0), ("epoch", ROS_TIME_NS)):
        bag = write_run(tmp_path / name, rows, mode="realtime", stamp_offset_ns=offset)
        out_dir = tmp_path / f"{name}_out"
        lines: list[str] = []
        for command in commands:
            args = [a.replace("BAG", str(bag)).replace("OUT", str(out_dir)) for a in command]
            code, out, err = eh_bag(args, capsys)
            assert code == 0, (name, args, out, err)
            lines += out.replace(str(out_dir), "OUT").replace(str(bag), "BAG").splitlines()
        printed[name] = lines
    return printed


def test_report_of_epoch_stamps_times_the_run_from_its_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    printed = _near_zero_and_epoch_outputs(tmp_path, capsys, [["report", "BAG", "--out", "OUT"]])
    near, epoch = printed["near_zero"], printed["epoch"]
    assert "mode: realtime" in near[0]
    # Watchdog events from the run's start (the first command), not at t=1797345669.323 s.
    events_at = near.index("watchdog (controller level changes):") + 1
    assert near[events_at : events_at + 3] == [
        "  t=0.000 s OK: tracking",
        "  t=0.200 s ERROR: safe command: joint_states stale",
        "  t=0.300 s OK: tracking",
    ]
    # Every line alike, the tracking window (t >= 2 s: 500 samples either way), its errors and the
    # control variation (per control period: float seconds near 1.8e9 s gave 0.99993 ms for 1 ms
    # before the bag counted its stamps from a whole second, eh_bag.bagread.RunData.stamp_origin_ns).
    assert epoch == near
    assert any(line.startswith("tracking (t >= 2 s, 500 samples): rms error") for line in near)
    documents = {
        name: yaml.safe_load((tmp_path / f"{name}_out" / "report.json").read_text()) for name in printed
    }
    metrics = {name: doc["metrics"] for name, doc in documents.items()}
    assert metrics["epoch"] == pytest.approx(metrics["near_zero"], rel=1e-9)
    events = {name: doc["watchdog_events"] for name, doc in documents.items()}
    assert [e["t_s"] for e in events["epoch"]] == pytest.approx([0.0, 0.2, 0.3], abs=1e-6)
    assert [e["t_s"] for e in events["near_zero"]] == pytest.approx([0.0, 0.2, 0.3], abs=1e-9)
    assert events["epoch"][1]["stamp_s"] == pytest.approx(ROS_TIME_NS * 1e-9 + 0.2, abs=1e-6)


def test_report_and_replay_of_epoch_stamps_equal_those_of_stamps_near_zero(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    commands = [
        ["report", "BAG", "--no-files"],
        ["replay", "BAG", "--check"],
        ["replay", "BAG", "--preset", "paper"],
    ]
    printed = _near_zero_and_epoch_outputs(tmp_path, capsys, commands)
    near, epoch = printed["near_zero"], printed["epoch"]
    assert "=> the recomputed commands reproduce the recorded ones" in near
    assert any("predicted rms error change with bcsm-hinf/paper" in line for line in near)
    assert epoch == near


# --- replay -------------------------------------------------------------------


def test_replay_reproduces_a_lockstep_closed_loop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_run(tmp_path / "run", closed_loop_rows(0.6))
    code, out, err = eh_bag(["replay", str(bag), "--check"], capsys)
    assert code == 0, out + err
    assert "reproduce the recorded ones" in out
    assert "600/600 within" in out


def test_replay_with_changed_parameters_reports_the_difference(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from eh_bag.replay import replay

    bag = write_run(tmp_path / "run", closed_loop_rows(2.5))
    code, out, err = eh_bag(["replay", str(bag), "--preset", "paper", "--check"], capsys)
    assert code == 1, out + err
    assert "the commands differ" in out
    assert "predicted rms error change with bcsm-hinf/paper" in out
    result = replay(bag, overrides={"u_max": 0.002}, progress=False)
    assert not result.comparison.agree
    assert result.predicted is not None
    # The bag is a simulation run: the prediction of the recorded law is the recorded run itself.
    assert result.predicted["recorded"] == pytest.approx(result.predicted["measured"], rel=1e-9)
    assert result.predicted["replayed"]["u_peak"] == pytest.approx(0.002)
