"""Relative topic names under the standard ``__ns`` (issue 14, item 5): two loops, one ROS domain.

Two ``eh-bringup run --mode realtime --namespace /loop_X`` runs at the same
time in one domain: each records its own topics under its namespace, and
every command of a loop answers a sample of its own simulator (the two
simulators' stamp grids differ in phase, so a controller that heard the
other loop's sensors would stamp commands with the other grid). In the
composed layout the controller has no DDS inputs, so that check mostly guards
the recorder and the simulator; the processes layout, where every input of the
controller comes over DDS, is run in lockstep (deterministic, two plants on
different references: each controller must log its own simulator's samples).
Two real-time loops whose controllers take every input over DDS run side by
side too, one in the driver layout and one in the processes layout, without
recorders (two such loops with their recorders did not fit the loaded 2-core
host of 2026-12-21: the controllers starved): each controller must step only
on its own simulator's samples and both must track. That run also guards
eh-bringup's monitor: /diagnostics is global and the status names carry no
namespace, so each node reports its full name (``diagnostics.KEY_NODE``) and a
run keeps the statuses of its own namespace.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from eh_bag.bagread import load_run
from eh_bringup.bringup import METRICS_START
from eh_bringup.processes import executable
from eh_msgs_py import topics

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NAMESPACES = ("/loop_a", "/loop_b")


def test_two_loops_in_two_namespaces_run_side_by_side(tmp_path: Path, ros_env: dict[str, str]) -> None:
    procs = {}
    for ns in NAMESPACES:
        name = ns.strip("/")
        argv = [executable("eh-bringup"), "run", "--mode", "realtime", "--duration", "3", "--quiet"]
        argv += ["--namespace", ns, "--run-dir", str(tmp_path / name), "--bag", str(tmp_path / f"{name}_bag")]
        argv += ["--param", "controller_node.fifo_priority=0"]
        procs[ns] = subprocess.Popen(
            argv, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
    outputs = {}
    for ns, proc in procs.items():
        try:
            outputs[ns], _ = proc.communicate(timeout=180)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == 0, (ns, outputs[ns])

    stamps: dict[str, dict[str, np.ndarray]] = {}
    for ns in NAMESPACES:
        name = ns.strip("/")
        run = load_run(tmp_path / f"{name}_bag", progress=False)
        assert run.namespace == ns
        control = [t for t in run.topic_counts if t not in (topics.DIAGNOSTICS.name, topics.CLOCK.name)]
        assert control, run.topic_counts
        assert all(t.startswith(ns + "/") for t in control), control
        # Integer nanoseconds of ROS time (each bag counts its stamps from its own origin).
        stamps[ns] = {
            topic: np.round(run.series[topic].stamp * 1e9).astype(np.int64) + run.stamp_origin_ns
            for topic in (topics.JOINT_STATES.name, topics.SERVOVALVE_COMMAND.name)
        }
    a, b = NAMESPACES
    for own, other in ((a, b), (b, a)):
        commands = stamps[own][topics.SERVOVALVE_COMMAND.name]
        mine = np.isin(commands // 1000, stamps[own][topics.JOINT_STATES.name] // 1000)  # to the microsecond
        theirs = np.isin(commands // 1000, stamps[other][topics.JOINT_STATES.name] // 1000)
        print(
            f"{own}: {commands.size} commands, {mine.mean():.1%} answer its samples, {theirs.sum()} other's"
        )
        assert commands.size > 1000
        # All but the safe commands (start, stop) answer one of the loop's own samples ...
        assert mine.mean() > 0.95, mine.mean()
        # ... and none the other loop's.
        assert not theirs.any()


def test_two_lockstep_loops_of_separate_processes_each_hear_only_their_own_sensors(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    """The processes layout, every input of each controller over DDS: two lockstep loops side by side,
    /loop_b on another reference, so the two plants move apart. Each controller's logged piston
    position must be its own simulator's sample of the same stamp (in its bag), exactly; a controller
    that heard the other loop's sensors logs the other loop's positions (or never completes)."""
    procs = {}
    references = {"/loop_a": "chen", "/loop_b": "excitation"}
    for ns, reference in references.items():
        name = ns.strip("/")
        argv = [executable("eh-bringup"), "run", "--mode", "lockstep", "--duration", "2", "--quiet"]
        argv += ["--layout", "processes", "--reference", reference, "--namespace", ns]
        argv += ["--run-dir", str(tmp_path / name), "--bag", str(tmp_path / f"{name}_bag")]
        procs[ns] = subprocess.Popen(
            argv, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
    for ns, proc in procs.items():
        try:
            output, _ = proc.communicate(timeout=180)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == 0, (ns, output)
    positions: dict[str, dict[int, float]] = {}
    for ns in NAMESPACES:
        name = ns.strip("/")
        run = load_run(tmp_path / f"{name}_bag", progress=False)
        assert run.namespace == ns
        piston = run.series[topics.JOINT_STATES.name]
        stamps = np.round(piston.stamp * 1e9).astype(np.int64) + run.stamp_origin_ns
        positions[ns] = dict(zip(stamps.tolist(), piston.values["x1"].tolist(), strict=True))
    for own, other in ((NAMESPACES[0], NAMESPACES[1]), (NAMESPACES[1], NAMESPACES[0])):
        log = np.genfromtxt(tmp_path / own.strip("/") / "controller.csv", delimiter=",", names=True)
        stamps = np.round(log["stamp"] * 1e9).astype(np.int64)
        mine = np.array([positions[own].get(s, np.nan) for s in stamps.tolist()])
        theirs = np.array([positions[other].get(s, np.nan) for s in stamps.tolist()])
        assert log.size >= 1900, log.size
        assert np.array_equal(log["x1"], mine, equal_nan=True), f"{own}: positions not its simulator's"
        # The plants moved apart (else the check above could not tell the loops apart).
        assert np.mean(np.abs(theirs - mine) > 1e-6) > 0.5, own


# Two real-time loops whose controllers take every input over DDS, side by side in one domain: one in the
# default namespace /eh (where a node that ignored the pushed namespace, naming a topic absolutely, would
# land), in the driver layout (the container with reference and controller, the simulator as a stand-in
# driver in its own process, the 'driver' law, chen); the other in /loop_b, in the processes layout
# (every node its own process, sine: the two pistons move apart). No recorders: two such loops with their
# recorders did not fit the loaded 2-core host of 2026-12-21 (the controllers starved). Each controller's
# log is the evidence: every tick with the stamp of the sample it stepped on. The third item is the bound
# on the best RMS error of the 0.5 s windows from METRICS_START on (the median until 2026-12-22): the
# driver loop, about 3x the 0.053-0.062 mm it gave in five runs under the machine-wide lock (load
# average 5-13 from other work); the processes loop has no real-time claim and its reference process
# is starved now and then on this host (0.4-2.6 mm medians in the same runs, a few reference-stale faults):
# a few mm, where a plant driven by the
# other loop's commands, or a controller on the other loop's samples, is tens of mm off.
WATCHDOG = ["--param", "controller_node.stale_timeout_s=0.05"]
TWO_LOOPS = {
    # The bound is a cross-talk bound, not the layout's tracking claim (tests/system/test_ros_realtime.py
    # holds each layout alone to 3x its figure): two real-time loops, seven processes, on a 2-core host.
    # Quiet, the driver loop's median of 0.5 s windows was 0.05-0.07 mm in five runs and 0.68 mm once
    # (a 16 mm window after a stall); a loop driven by the other loop's commands or samples gave 8.5 mm
    # and 77 mm (the planted bugs of issue 27).
    # Both with a 50 ms watchdog (as the bad-message tests): with the shipped 10 ms one, the host's
    # hiccups under seven processes gave brief stale faults (11.2 ms), the law's resumption a piston
    # speed beyond the 2 m/s limit, and the envelope's LIMIT hold seconds of 20-70 mm windows in 6 of
    # 10 runs of 2026-12-22 (the commit before this session's changes alike: 3 of 4).
    topics.DEFAULT_NAMESPACE: ("driver", ["--reference", "chen", *WATCHDOG], 1e-3),
    "/loop_b": (
        "processes",
        ["--reference", "sine", "--param", "controller_node.reference_timeout_s=0.5", *WATCHDOG],
        5e-3,
    ),
}
TWO_LOOPS_DURATION = 4.0


def test_two_realtime_loops_over_dds_each_hear_only_their_own_loop(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    """Each controller steps only on its own simulator's samples: no stamp it logged is one the other
    loop's controller logged (the two simulators' stamp grids differ in phase), and both track their own
    references. A node that listened to the other namespace for one topic steps on the other loop's
    samples (a controller), or drives its plant with the other loop's commands (a simulator), and its
    loop stops tracking."""
    procs = {}
    for ns, (layout, extra, _) in TWO_LOOPS.items():
        name = ns.strip("/")
        argv = [
            executable("eh-bringup"),
            "run",
            "--mode",
            "realtime",
            "--duration",
            f"{TWO_LOOPS_DURATION:g}",
        ]
        argv += [
            "--no-record",
            "--quiet",
            "--layout",
            layout,
            "--namespace",
            ns,
            "--run-dir",
            str(tmp_path / name),
        ]
        procs[ns] = subprocess.Popen(
            argv + extra, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
    outputs = {}
    try:
        for ns, proc in procs.items():
            outputs[ns], _ = proc.communicate(timeout=180)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    for ns, proc in procs.items():
        assert proc.returncode == 0, (ns, outputs[ns])
    logs = {
        ns: np.genfromtxt(tmp_path / ns.strip("/") / "controller.csv", delimiter=",", names=True)
        for ns in TWO_LOOPS
    }
    own_ns, other_ns = list(TWO_LOOPS)
    found = {}
    for own, other in ((own_ns, other_ns), (other_ns, own_ns)):
        layout = TWO_LOOPS[own][0]
        log = logs[own]
        engaged = log[int(np.argmax(log["ok"] > 0)) :]
        stamps = engaged["stamp"][np.isfinite(engaged["stamp"])]
        # The stamp floats as both controllers compute them from the same header: equal when the sample is.
        heard = int(np.count_nonzero(np.isin(stamps, logs[other]["stamp"])))
        t = engaged["t"] - engaged["t"][0]
        error = engaged["x1"] - engaged["r"]
        rms = [
            float(np.sqrt(np.nanmean(error[(t >= b) & (t < b + 0.5)] ** 2)))
            for b in np.arange(METRICS_START, t[-1] - 0.5 + 1e-9, 0.5)
        ]
        safe = int(np.count_nonzero(engaged["ok"] <= 0))
        found[own] = (engaged.size, np.unique(stamps).size, heard, safe, rms)
        print(
            f"{own} ({layout}): {engaged.size} ticks from the engagement, {np.unique(stamps).size} samples, "
            f"{heard} of them the other loop's; {safe} safe ticks; RMS per 0.5 s [mm]: "
            + ", ".join(f"{1e3 * r:.3f}" for r in rms)
        )
    # No controller stepped on a sample of the other loop ...
    assert all(heard == 0 for _, _, heard, _, _ in found.values()), found
    for own, (ticks, samples, _, safe, rms) in found.items():
        layout, _, bound = TWO_LOOPS[own]
        assert ticks > 0.8 * TWO_LOOPS_DURATION / 1e-3, (own, ticks)
        # ... and each loop tracks its own reference.
        assert len(rms) >= 3, (own, rms)
        # Its best half-second window: a plant driven by both loops' commands tracks in none, while the
        # host's stalls on this 2-core machine (seven processes, two loops' SCHED_FIFO threads) throw a
        # loop into seconds of LIMIT hold after a speed spike now and then (medians of 9-35 mm in 3 of
        # 12 runs of 2026-12-22; the commit before this session's changes alike).
        assert float(np.nanmin(rms)) < bound, (own, rms)
        if layout == "driver":
            # The shipped layout: a step on every sample, the law on (a safe tick now and then from the
            # host beside the other loop: 0-10 of about 4300 seen).
            # (0.91 once in a fresh-clone CI run: the host beside the other loop; the cross-talk a
            # listener of the other namespace gives is tracking tens of mm off, or heard > 0.)
            assert samples > 0.85 * ticks, (own, samples, ticks)
            assert safe <= 0.01 * ticks, (own, safe)
