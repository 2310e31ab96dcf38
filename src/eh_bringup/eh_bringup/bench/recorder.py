"""Recorder under load: every contract topic at 1 kHz from another process; drops, throughput, CPU.

    python -m eh_bringup.bench.recorder                  # 20 s (EH_BENCH_RECORDER_DURATION overrides)
    python -m eh_bringup.bench.recorder --duration 600   # the issue's 10 minutes
    python -m eh_bringup.bench.recorder --publisher-depth 1000 --recorder-fifo 10

A publisher process (:mod:`eh_bag.loadgen`) sends one message per period on
each of the seven topics of :data:`eh_msgs_py.topics.ALL_TOPICS` (joint
states, load pressure, spool, command, reference, /diagnostics, /clock) with
the contract's QoS; ``recorder_node`` records them to a bag in a temporary
folder (``--keep DIR`` keeps it). Printed, not asserted: published against
recorded per topic (from metadata.yaml and, independently, from the MCAP
summary statistics), write throughput [msg/s, MB/s], the recorder's CPU
use over the publishing window [% of one core] and the publisher's for
comparison, and how long the clean shutdown (SIGINT to closed bag) took.
``--publisher-depth`` replaces the contract's history depth of the
publishers (how long a reliable publisher keeps a sample for a subscriber
that has not acknowledged it), ``--recorder-fifo`` runs the recorder under
SCHED_FIFO: the two remedies when a loaded machine starves the recorder.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import yaml
from mcap.reader import make_reader

from eh_bringup.processes import ManagedProcess, ProcessGroup, ros_argv, write_params_file
from eh_msgs_py.runtime.environment import lease_domain, local_ros_env

DEFAULT_DURATION_S = 20.0
DURATION_ENV = "EH_BENCH_RECORDER_DURATION"
_CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a running process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS


def _mcap_counts(bag: Path, parts: list[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for name in parts:
        with (bag / name).open("rb") as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            continue
        for channel_id, n in summary.statistics.channel_message_counts.items():
            topic = summary.channels[channel_id].topic
            counts[topic] = counts.get(topic, 0) + n
    return counts


def _wait_for_publishing(loadgen: ManagedProcess, settle_s: float) -> None:
    """Block until the publisher found its subscribers and starts sending (its first output line)."""
    deadline = time.monotonic() + 120.0
    while loadgen.running() and "publishing" not in loadgen.log_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(settle_s)


def run(duration: float, rate: float, keep: Path | None, depth: int | None = None, fifo: int = 0) -> None:
    """Run the benchmark once and print its figures."""
    work = Path(tempfile.mkdtemp(prefix="eh_bench_recorder_"))
    bag = (keep or work) / "bench_bag"
    with lease_domain() as lease:
        env = local_ros_env(lease.domain_id, force=True)
        env["PYTHONUNBUFFERED"] = "1"
        with ProcessGroup(env, work / "logs") as group:
            params = write_params_file(
                work / "recorder.yaml",
                {"recorder_node": {"output": str(bag), "record_clock": True, "fifo_priority": fifo}},
            )
            recorder = group.start("recorder", ros_argv("recorder_node", [params]))
            loadgen = group.start(
                "loadgen",
                [
                    sys.executable,
                    "-m",
                    "eh_bag.loadgen",
                    "--rate",
                    str(rate),
                    "--duration",
                    str(duration),
                    "--announce",
                    *(["--depth", str(depth)] if depth is not None else []),
                ],
            )
            _wait_for_publishing(loadgen, 0.0)
            wall0, rec0, gen0 = time.monotonic(), cpu_seconds(recorder.pid), cpu_seconds(loadgen.pid)
            while loadgen.running() and time.monotonic() - wall0 < duration:
                time.sleep(0.05)
            wall1, rec1, gen1 = time.monotonic(), cpu_seconds(recorder.pid), cpu_seconds(loadgen.pid)
            loadgen.popen.wait(timeout=duration + 120.0)
            stop0 = time.monotonic()
            recorder_code = recorder.stop(timeout=120.0)
            stop_s = time.monotonic() - stop0
            lines = [x for x in loadgen.log_text().splitlines() if x.startswith("{")]
            recorder_log = recorder.log_text()
    if not lines or recorder_code != 0:
        print(f"publisher or recorder failed (recorder exit {recorder_code}):\n{recorder_log[-2000:]}")
        return
    report = json.loads(lines[-1])
    published: dict[str, int] = report["published"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    in_files = _mcap_counts(bag, info["relative_file_paths"])
    size = sum((bag / p).stat().st_size for p in info["relative_file_paths"])
    elapsed = float(report["publishing_s"])
    print(
        f"load: {len(published)} topics x {rate:g} Hz for {duration:g} s, publisher depth "
        f"{'of the contract' if depth is None else depth}, recorder "
        f"{f'SCHED_FIFO {fifo}' if fifo else 'normal priority'} (first to last message {elapsed:.1f} s)"
    )
    print(f"{'topic':<26} {'published':>10} {'recorded':>10} {'in MCAP':>10} {'dropped':>8}")
    for topic, n in published.items():
        got = recorded.get(topic, 0)
        print(f"{topic:<26} {n:>10} {got:>10} {in_files.get(topic, 0):>10} {n - got:>8}")
    total_pub, total_rec = sum(published.values()), sum(recorded.get(t, 0) for t in published)
    window = wall1 - wall0
    print(f"total: {total_pub} published, {total_rec} recorded, {total_pub - total_rec} dropped")
    print(
        f"write throughput: {total_rec / elapsed:.0f} msg/s over the publishing time, "
        f"{size / elapsed / 1e6:.2f} MB/s to disk; bag {size / 1e6:.1f} MB in {len(info['files'])} part(s)"
    )
    print(
        f"CPU over {window:.1f} s of load [% of one core]: recorder {100 * (rec1 - rec0) / window:.0f} %, "
        f"publisher {100 * (gen1 - gen0) / window:.0f} %"
    )
    print(f"clean shutdown (SIGINT to closed bag): {stop_s:.2f} s")
    if keep is None:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"bag kept in {bag}")


def main(argv: list[str] | None = None) -> int:
    """Command line of the benchmark."""
    parser = argparse.ArgumentParser(
        prog="python -m eh_bringup.bench.recorder", description=__doc__.split("\n\n")[0]
    )
    default = float(os.environ.get(DURATION_ENV, DEFAULT_DURATION_S))
    parser.add_argument(
        "--duration",
        type=float,
        default=default,
        help=f"publishing time [s] (default {default:g}; the issue's goal: 600)",
    )
    parser.add_argument("--rate", type=float, default=1000.0, help="messages per second per topic [Hz]")
    parser.add_argument(
        "--publisher-depth",
        type=int,
        default=None,
        help="publishers' history depth (default: the contract's): how long the recorder may stall",
    )
    parser.add_argument(
        "--recorder-fifo", type=int, default=0, help="SCHED_FIFO priority of the recorder (0: normal)"
    )
    parser.add_argument("--keep", type=Path, default=None, help="keep the bag in this folder")
    args = parser.parse_args(argv)
    run(args.duration, args.rate, args.keep, args.publisher_depth, args.recorder_fifo)
    return 0


if __name__ == "__main__":
    sys.exit(main())
