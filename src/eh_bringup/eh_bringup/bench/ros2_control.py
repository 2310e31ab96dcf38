"""The loop on a ros2_control rig, through the stand-in: tracking, faults, the safe command (printed only).

    python -m eh_bringup.bench.ros2_control [--duration 60] [--pauses 10] [--command-type JointState]

Real time, ``eh-bringup run --mode realtime --no-sim --ros2-control FILE`` (recorded, as a user runs
it) with the stand-in rig (``python -m eh_bringup.rig_standin``, its own process: /joint_states as
joint_state_broadcaster publishes it, commands as forward_command_controller takes them, the plant
core at 1 kHz):

1. ``--duration`` s of tracking: RMS and max error (the bag's report, t >= 2 s), watchdog faults,
   the commands the rig took, and (JointState commands, stamped) how many periods after their sample
   the commands acted;
2. a run of ``--pauses`` stops of /joint_states (0.3 s each, every 2 s): the delay from the rig's
   last sample to the first safe command ([0.0]) it received, per stop (the stand-in's steady clock),
   and where that time went: the controller's stamp of the safe command and its reception by the rig's
   DDS, from the last sample's stamp (JointState commands), besides a command's round trip.

Goals (issue 30): RMS within 1.5x of ``bench loop``'s separate-driver figure (0.059 mm: <= 0.089 mm),
no watchdog fault in 60 s, the safe command within 12 ms. Nothing is asserted. Run it under the
machine's real-time lock (``flock /tmp/eh-rt.lock``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from eh_bringup.bringup import CONTROLLER_LOG, log_metrics
from eh_bringup.processes import ProcessGroup, executable
from eh_msgs_py.runtime.environment import lease_domain, local_ros_env

DRIVER_RMS_MM = 0.059
"""bench loop's separate-driver figure (README, 60 s x 5)."""


def _run(
    work: Path,
    env: dict[str, str],
    duration: float,
    command_type: str,
    standin: list[str],
    loop: tuple[str, ...] = (),
) -> tuple[dict[str, Any], dict[str, Any]]:
    """One run: (the bag report's JSON, the stand-in's report)."""
    rig = work / "rig.yaml"
    rig.write_text(yaml.safe_dump({"command_type": command_type}), encoding="utf-8")
    group = ProcessGroup(env, work / "logs")
    report = work / "standin.json"
    try:
        group.start(
            "rig_standin",
            [
                sys.executable,
                "-m",
                "eh_bringup.rig_standin",
                "--duration",
                str(duration + 300.0),
                "--command-type",
                command_type,
                "--report",
                str(report),
                *standin,
            ],
        )
        done = subprocess.run(
            [
                executable("eh-bringup"),
                "run",
                "--mode",
                "realtime",
                "--no-sim",
                "--ros2-control",
                str(rig),
                "--duration",
                str(duration),
                "--run-dir",
                str(work / "run"),
                "--bag",
                str(work / "bag"),
                "--quiet",
                *loop,
            ],
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode != 0:
            print(f"eh-bringup failed ({done.returncode}): {done.stderr[-500:]}", file=sys.stderr)
    finally:
        group.stop_all()
    bag_report = json.loads((work / "run" / "report" / "report.json").read_text(encoding="utf-8"))
    # bench loop's definition (the controller's per-tick log, as eh-sim), beside the bag report's.
    bag_report["log_metrics"] = log_metrics(work / "run" / CONTROLLER_LOG, math.inf)
    return bag_report, json.loads(report.read_text(encoding="utf-8"))


def main(argv: list[str] | None = None) -> None:
    """Print the figures of a tracking run and a run with stops of /joint_states."""
    parser = argparse.ArgumentParser(prog="bench ros2_control", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="[s] the tracking run (default 60)")
    parser.add_argument("--pauses", type=int, default=10, help="stops of /joint_states (default 10)")
    parser.add_argument("--command-type", choices=("Float64MultiArray", "JointState"), default="JointState")
    parser.add_argument(
        "--command-qos",
        choices=("reliable", "best_effort"),
        default="reliable",
        help="the stand-in's command subscription (reliable: as forward_command_controller's)",
    )
    parser.add_argument(
        "--stale-timeout",
        type=float,
        help="[s] the controller's stale_timeout_s for both runs (default: the preset's 0.01)",
    )
    args = parser.parse_args(argv)
    loop = (
        ()
        if args.stale_timeout is None
        else ("--param", f"controller_node.stale_timeout_s={args.stale_timeout}")
    )
    with lease_domain() as lease, tempfile.TemporaryDirectory(prefix="eh-bench-r2c-") as tmp:
        env = local_ros_env(lease.domain_id, force=True)
        work = Path(tmp)
        (work / "track").mkdir()
        qos = ["--command-qos", args.command_qos]
        report, standin = _run(work / "track", env, args.duration, args.command_type, qos, loop)
        metrics, totals = report["metrics"], report["totals"]
        rms_mm = report["log_metrics"]["rms_error_m"] * 1e3
        log_max_mm = report["log_metrics"]["max_error_m"] * 1e3
        print(
            f"ros2_control stand-in, {args.command_type} commands ({args.command_qos} at the rig), "
            f"{args.duration:g} s real time (t >= 2 s)"
            + ("" if args.stale_timeout is None else f", stale_timeout_s {args.stale_timeout:g} s")
            + ":"
        )
        print(
            f"  rms error {rms_mm:.3f} mm ({rms_mm / DRIVER_RMS_MM:.2f}x the separate driver's "
            f"{DRIVER_RMS_MM} mm; goal <= 1.5x), max error {log_max_mm:.3f} mm (the controller's log, "
            f"as bench loop); the bag's report: {metrics['rms_error_m'] * 1e3:.3f} mm, "
            f"max {metrics['max_error_m'] * 1e3:.3f} mm"
        )
        print(
            f"  watchdog faults {totals['faults_total']:g} (goal 0), "
            f"safe ticks {totals['safe_ticks_total']:g}, rejected {totals['rejected_total']:g}; "
            f"the rig took {standin['commands']} commands"
        )
        ages = standin.get("command_age_periods", {})
        if ages:
            total = sum(ages.values())
            shown = ", ".join(
                f"{k}{'+' if k == '4' else ''}: {v / total * 100:.1f} %" for k, v in ages.items()
            )
            print(f"  periods from a sample to its command acting (stamped commands): {shown}")
        if args.pauses > 0:
            (work / "pauses").mkdir()
            every = 2.0
            duration = 2.0 + every * args.pauses
            pauses = ["--pause-at", "2", "--pause-for", "0.3", "--pause-every", str(every)]
            pauses += ["--pause-count", str(args.pauses)]
            _, stopped = _run(work / "pauses", env, duration, args.command_type, [*qos, *pauses], loop)
            delays = stopped["safe_delays_ms"]
            if delays:
                print(
                    f"  /joint_states stopped {len(delays)} times: the safe command [0.0] at the rig "
                    f"{statistics.median(delays):.1f} ms median, {max(delays):.1f} ms worst after its last "
                    f"sample (goal 12 ms); unanswered stops {stopped['unanswered_pauses']}"
                )
                # Where the time went, each from the last sample's stamp (its boundary, system clock).
                parts = [("the controller stamped it (sent)", stopped.get("safe_stamped_ms", []))]
                parts.append(("the rig's DDS received it", stopped.get("safe_received_ms", [])))
                parts.append(("the rig's loop took it", stopped.get("safe_taken_ms", [])))
                shown = "; ".join(
                    f"{name} {statistics.median(v):.2f} ms median, {max(v):.2f} worst"
                    for name, v in parts
                    if v
                )
                print(f"  from the last sample's stamp (its boundary): {shown}")
                trip = stopped.get("round_trip_ms") or standin.get("round_trip_ms")
                if trip:
                    print(
                        f"  a command's round trip (its sample's stamp to its reception at the rig, "
                        f"{trip['count']} commands): {trip['median']:.3f} ms median, {trip['p99']:.3f} ms "
                        f"99th percentile, {trip['max']:.3f} ms max"
                    )
            else:
                print("  /joint_states stopped: no safe command received", file=sys.stderr)


if __name__ == "__main__":
    main()
