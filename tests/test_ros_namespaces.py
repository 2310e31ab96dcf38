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
Two real-time loops of the processes or driver layout side by side did not
engage on the loaded 2-core host of 2026-12-21 (controllers starved, 23-905
commands in runs of 3 s), so they are not run here.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from eh_bag.bagread import load_run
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
