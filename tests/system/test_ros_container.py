"""The container and eh-bringup's process handling, with real processes over real DDS.

- composed (one container process, the ordered cycle) and separate processes publish the same lockstep
  commands, both the offline loop's;
- the ``container`` console script refuses a bad ``--nodes`` with one line and exit status 2;
- SIGINT, SIGTERM and SIGHUP to ``eh-bringup`` stop the run the same way: every node stopped, the bag
  closed and readable, exit status 128 + the signal, no process left behind;
- a SIGKILLed ``eh-bringup``: its nodes notice (PR_SET_PDEATHSIG), the controller's last command is the
  safe command, the recorder closes its bag, nothing is left running within a few seconds.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import RosProbe, wait_until
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState

from eh_bag.info import bag_info
from eh_bringup.bringup import REFERENCE, RunOptions, RunResult, process_set, run_stack
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BIN = Path(sys.executable).parent


def _lockstep_commands(run_dir: Path, domain: int, layout: str) -> np.ndarray:
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=2.0,
            record=False,
            run_dir=run_dir,
            progress=False,
            domain_id=domain,
            layout=layout,
        )
    )
    assert result.completed, f"{layout} lockstep run did not complete; logs in {run_dir}"
    assert all(code == 0 for code in result.exit_codes.values()), result.exit_codes
    expected = {
        "composed": {"container"},
        "processes": {"controller_node", "reference_node", "plant_sim_node"},
    }
    assert set(result.exit_codes) == expected[layout]
    log = np.genfromtxt(result.controller_log, delimiter=",", names=True)
    assert len(log) == 2000
    assert log["ok"].all()
    return log


def _recorded_lockstep(
    run_dir: Path, domain: int, duration: float, node_params: dict[str, dict[str, Any]]
) -> RunResult:
    """A composed lockstep run recorded into ``run_dir/bag``, completed (asserted)."""
    result = run_stack(
        RunOptions(
            mode="lockstep",
            duration=duration,
            record=True,
            run_dir=run_dir,
            bag_dir=run_dir / "bag",
            progress=False,
            domain_id=domain,
            node_params=node_params,
        )
    )
    assert result.completed, f"the run did not complete; logs in {run_dir}"
    return result


def test_composed_and_separate_processes_publish_the_same_lockstep_commands(
    tmp_path: Path, ros_domain: int
) -> None:
    composed = _lockstep_commands(tmp_path / "composed", ros_domain, "composed")
    separate = _lockstep_commands(tmp_path / "processes", ros_domain, "processes")
    np.testing.assert_array_equal(composed["t"], separate["t"])
    # The same law on the same samples: equal to rounding (both equal the offline loop, test_ros_lockstep).
    np.testing.assert_allclose(composed["u"], separate["u"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(composed["x1"], separate["x1"], rtol=0, atol=1e-12)
    assert np.max(np.abs(composed["u"])) > 1e-3, "the commands must not be trivially zero"


def test_container_refuses_unknown_node_kinds(ros_env: dict[str, str]) -> None:
    done = subprocess.run(
        [str(BIN / "container"), "--nodes", "reference,planner"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    assert "'planner' is not one of" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def _children(pid: int) -> list[int]:
    """Every process started with EH_PARENT_PID=pid (the bringup's node processes)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"EH_PARENT_PID={pid}".encode() in environ:
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8")
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _still_running(children: list[int], run_dir: Path) -> str:
    """The failure message: which node processes are alive, where their threads wait, their log tails."""
    lines = ["nodes still running:"]
    for pid in children:
        if not _alive(pid):
            continue
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        lines.append(f"  {pid}: {cmdline[:200]}")
        for task in sorted(Path(f"/proc/{pid}/task").iterdir()):
            try:
                comm = (task / "comm").read_text().strip()
                wchan = (task / "wchan").read_text().strip()
                state = (task / "stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            lines.append(f"    thread {task.name} {comm}: state {state}, waits in {wchan}")
    for log in sorted(run_dir.glob("*.log")):
        tail = log.read_text(encoding="utf-8", errors="replace").splitlines()[-15:]
        lines += [f"--- {log.name} (last lines)", *tail]
    return "\n".join(lines)


def _start_bringup(
    tmp_path: Path, env: dict[str, str], name: str, layout: str | None = None
) -> tuple[subprocess.Popen[str], Path]:
    """A recorded real-time eh-bringup run, long enough to be stopped; returns once the loop tracks with
    the node processes of ``--layout layout`` (without ``layout``: no ``--layout``, the default's)."""
    bag = tmp_path / f"{name}-bag"
    layout_args = () if layout is None else ("--layout", layout)
    proc = subprocess.Popen(
        [
            *(str(BIN / "eh-bringup"), "run", "--mode", "realtime", "--duration", "120", *layout_args),
            *("--run-dir", str(tmp_path / name), "--bag", str(bag)),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    assert proc.stdout is not None
    try:
        end = time.monotonic() + 90.0
        for line in proc.stdout:
            if "controller OK" in line or time.monotonic() > end:
                break
        assert proc.poll() is None, "eh-bringup ended before the loop tracked"
        expected = [p.executable for p in process_set(mode="realtime", layout=layout or "composed")]
        if layout is None:
            # The default real-time simulation: one container hosting every node, the recorder included.
            assert expected == ["container"], expected
        children = _children(proc.pid)
        assert len(children) == len(expected), (expected, children)
    except BaseException:
        # A failed start must not leave a 120 s loop running into the next tests.
        nodes = _children(proc.pid)
        os.killpg(proc.pid, signal.SIGKILL)
        for pid in nodes:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        proc.wait()
        raise
    return proc, bag


def _commands_in(bag: Path) -> int:
    """Commands in a closed, readable bag (bag_info raises BagError on an unclosed or damaged one)."""
    info = bag_info(bag, progress=False)
    return int(next(t["count"] for t in info["topics"] if t["name"] == topics.SERVOVALVE_COMMAND.resolve()))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_bringup_stops_every_node_on_sigint_sigterm_sighup(
    tmp_path: Path, ros_env: dict[str, str], sig: signal.Signals
) -> None:
    proc, bag = _start_bringup(tmp_path, ros_env, sig.name)
    children = _children(proc.pid)
    try:
        time.sleep(1.0)
        proc.send_signal(sig)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 128 + sig, output
    assert f"{sig.name}: every node stopped" in output
    assert not [pid for pid in children if _alive(pid)], "a node outlived eh-bringup"
    # A closed bag (bag_info refuses an unclosed one) holding the commands of the second the loop ran;
    # 386 of about 1000 were recorded in one run beside two other test sessions, so the bound is loose.
    assert _commands_in(bag) > 100, "the bag was not closed with the run's commands"


def test_nodes_of_a_killed_bringup_stop_cleanly(
    tmp_path: Path, ros_env: dict[str, str], ros_probe: RosProbe
) -> None:
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    proc, bag = _start_bringup(tmp_path, ros_env, "killed")
    children = _children(proc.pid)
    try:
        assert wait_until(lambda: any(m.effort[0] != 0.0 for m in commands.since(time.monotonic() - 0.5)), 10)
        killed = time.monotonic()
        proc.kill()
        proc.wait(timeout=10)
        # The nodes notice at once (SIGTERM from the kernel) and stop cleanly: bounded, not a timing goal.
        assert wait_until(lambda: not any(_alive(pid) for pid in children), 15.0), _still_running(
            children, tmp_path / "killed"
        )
        stopped = time.monotonic() - killed
    finally:
        for pid in children:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    print(f"nodes of the killed eh-bringup stopped {stopped:.2f} s after the SIGKILL")
    received = commands.since(killed - 1.0)
    assert received, "no command seen around the kill"
    assert received[-1].effort[0] == 0.0, "the controller's last command must be the safe command"
    # A closed bag (bag_info refuses an unclosed one) holding the commands of the second the loop ran;
    # 386 of about 1000 were recorded in one run beside two other test sessions, so the bound is loose.
    assert _commands_in(bag) > 100, "the bag was not closed with the run's commands"


def test_a_reference_published_at_100_hz_still_feeds_the_controller_every_period(
    tmp_path: Path, ros_domain: int
) -> None:
    logs = {}
    for rate in (1000.0, 100.0):
        run_dir = tmp_path / f"rate{rate:g}"
        result = _recorded_lockstep(run_dir, ros_domain, 2.0, {REFERENCE.name: {"rate_hz": rate}})
        info = bag_info(run_dir / "bag", progress=False)
        counts = {t["name"]: int(t["count"]) for t in info["topics"]}
        published = counts[topics.REFERENCE.resolve()]
        assert abs(published - 2.0 * rate) <= 0.02 * 2.0 * rate + 2, (rate, published)
        logs[rate] = np.genfromtxt(result.controller_log, delimiter=",", names=True)
    # The topic is thinned, not the controller's reference: the same commands either way.
    np.testing.assert_array_equal(logs[1000.0]["u"], logs[100.0]["u"])
    np.testing.assert_array_equal(logs[1000.0]["r"], logs[100.0]["r"])


def test_the_cycle_takes_over_the_clocks_of_the_nodes_that_follow_sim_time(ros_domain: int) -> None:
    """Lockstep in the container: a follower's /clock subscription goes (its take_clock), the cycle sets
    its clock; a node on the system clock gives none."""
    import rclpy
    import rclpy.utilities
    from rclpy.clock_type import ClockType
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.time import Time

    from eh_bringup.container import take_clocks
    from eh_msgs_py.hosted import HostedNodeMixin

    class Hosted(Node, HostedNodeMixin):
        pass

    rclpy.init(args=[], domain_id=ros_domain)
    sim_time = [Parameter("use_sim_time", Parameter.Type.BOOL, True)]
    nodes = [
        Hosted("follower_a", parameter_overrides=sim_time),
        Hosted("follower_b", parameter_overrides=sim_time),
        Hosted("wall_clock_node"),
    ]
    try:

        def clock_subscriptions(node: Node) -> int:
            return sum(1 for s in node.subscriptions if s.topic_name == "/clock")

        assert [clock_subscriptions(n) for n in nodes] == [1, 1, 0]
        clocks = take_clocks(nodes)
        assert clocks == [nodes[0].get_clock(), nodes[1].get_clock()]
        # The followers no longer subscribe; a node on the system clock is left alone.
        assert [clock_subscriptions(n) for n in nodes] == [0, 0, 0]
        for clock in clocks:
            clock.set_ros_time_override(Time(nanoseconds=1_234_000_000, clock_type=ClockType.ROS_TIME))
        assert [n.get_clock().now().nanoseconds for n in nodes[:2]] == [1_234_000_000] * 2
        assert nodes[2].get_clock().now().nanoseconds > 1_000_000_000 * 1_000_000_000
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.utilities.try_shutdown()


def test_the_hosted_recorder_clock_subscription_is_destroyed_too(ros_domain: int, tmp_path: Path) -> None:
    """The recorder's own subscriptions do not hide its TimeSource's /clock subscription from rclpy (its
    list was once replaced, and the subscription could not be destroyed)."""
    import rclpy
    import rclpy.utilities

    from eh_bag.recorder_node import Recorder
    from eh_bringup.container import take_clocks

    output = tmp_path / "bag"
    args = ["--ros-args", "-p", f"output:={output}", "-p", "use_sim_time:=true", "-p", "record_clock:=true"]
    rclpy.init(args=args, domain_id=ros_domain)
    recorder = Recorder()
    try:
        names = sorted(s.topic_name for s in recorder.subscriptions)
        # The raw /clock subscription it records and the TimeSource's, both in rclpy's list.
        assert names.count("/clock") == 2, names
        assert take_clocks([recorder]) == [recorder.get_clock()]
        assert sorted(s.topic_name for s in recorder.subscriptions).count("/clock") == 1
    finally:
        recorder.finish()
        recorder.destroy_node()
        rclpy.utilities.try_shutdown()
    assert (output / "metadata.yaml").is_file()


def test_the_hosted_recorder_takes_the_loop_at_publication_and_other_processes_still_get_it(
    tmp_path: Path, ros_domain: int
) -> None:
    """Composed lockstep, the recorder in the container: it takes the loop's five 1 kHz topics at
    publication (no DDS delivery inside the process); every period is in the bag, every message decodes
    with rosbags (which refuses stray bytes after a message), and a subscriber in another process (this
    test's, which the simulator's start gate waits for) still receives joint_states, the bag's samples."""
    from rosbags.highlevel import AnyReader

    from eh_bringup.bringup import SIMULATOR

    probe = RosProbe(ros_domain)
    piston = topics.JOINT_STATES.resolve()
    try:
        received = probe.subscribe(JointState, piston, CONTROL_QOS)
        run_dir = tmp_path / "run"
        # The recorder and this test's subscriber on joint_states before the first sample.
        gate = {"joint_states": 2, "load_pressure": 1, "spool": 1, "clock": 1}
        _recorded_lockstep(run_dir, ros_domain, 4.0, {SIMULATOR.name: {"min_subscribers": gate}})
        wait_until(lambda: len(received.messages) > 0, timeout=2.0)
        with received.lock:
            got = {
                (m.header.stamp.sec, m.header.stamp.nanosec): m.position[0] for m in list(received.messages)
            }
    finally:
        probe.close()
    log = (run_dir / "container.log").read_text()
    loop = [
        t.resolve()
        for t in (
            topics.JOINT_STATES,
            topics.LOAD_PRESSURE,
            topics.SPOOL,
            topics.REFERENCE,
            topics.SERVOVALVE_COMMAND,
        )
    ]
    tapped = next((line for line in log.splitlines() if "at publication" in line), "")
    assert all(name in tapped for name in loop), log[-2000:]
    counts: dict[str, int] = {}
    in_bag: dict[tuple[int, int], float] = {}
    with AnyReader([run_dir / "bag"]) as reader:
        for connection, _, raw in reader.messages():
            msg: Any = reader.deserialize(raw, connection.msgtype)  # raises on stray bytes
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == piston:
                in_bag[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = float(msg.position[0])
    assert all(counts.get(name) == 4000 for name in loop), counts
    assert counts.get("/clock") == 4000, counts
    # Matched before the first sample (the gate): the subscriber got samples, each the bag's.
    assert got, "no joint_states reached the subscriber in another process"
    assert all(in_bag.get(stamp) == x1 for stamp, x1 in got.items())


def test_a_tapped_topic_is_recorded_from_dds_again_when_its_publisher_goes(
    ros_domain: int, tmp_path: Path
) -> None:
    """record_from: what is published is recorded without a DDS subscription; when the node destroys the
    publisher (a lifecycle cleanup), the recorder subscribes to the topic again."""
    import rclpy
    import rclpy.utilities
    from rclpy.node import Node

    from eh_bag.recorder_node import Recorder
    from eh_msgs_py import conversions as conv
    from eh_msgs_py.samples import Command

    output = tmp_path / "bag"
    rclpy.init(args=["--ros-args", "-p", f"output:={output}"], domain_id=ros_domain)
    recorder = Recorder()
    node = Node("tapped_publisher")
    name = topics.SERVOVALVE_COMMAND.resolve(recorder.get_namespace())
    try:
        publisher = node.create_publisher(JointState, name, CONTROL_QOS)
        subscribed = [s.topic_name for s in recorder.subscriptions]
        assert recorder.record_from(node, publisher)
        assert not recorder.record_from(node, publisher), "a topic is tapped once"
        assert [s.topic_name for s in recorder.subscriptions].count(name) == subscribed.count(name) - 1
        for k in range(3):
            publisher.publish(conv.command_msg(Command(k * 1e-3, 0.5 * k)))
        assert recorder.drain() == 3
        node.destroy_publisher(publisher)
        recorder._check_tapped()
        assert [s.topic_name for s in recorder.subscriptions].count(name) == subscribed.count(name)
    finally:
        recorder.finish()
        recorder.destroy_node()
        node.destroy_node()
        rclpy.utilities.try_shutdown()
    index = recorder.topic_names.index(name)
    assert recorder.received[index] == 3
    assert recorder.writer.topic_counts[index] == 3


@pytest.mark.parametrize(
    ("layout", "sig"), [("driver", signal.SIGTERM), ("processes", signal.SIGINT)], ids=["driver", "processes"]
)
def test_bringup_of_separate_processes_stops_every_node_on_a_stop_signal(
    tmp_path: Path, ros_env: dict[str, str], ros_probe: RosProbe, layout: str, sig: signal.Signals
) -> None:
    """The layouts with the plant in another process (``--layout driver``: SIGTERM, as systemd stops it;
    ``--layout processes``: SIGINT, Ctrl-C): every node process stopped, exit status 128 + the signal,
    the recorder's bag closed and readable with the run's commands. While the loop runs, the graph shows
    the real-time QoS of these layouts (docs/architecture.md): the controller's sensor subscriptions and
    the simulator's command subscription best effort (a reliable reader holds newer commands behind a lost
    datagram), on the loop that tracks."""
    proc, bag = _start_bringup(tmp_path, ros_env, layout, layout=layout)
    children = _children(proc.pid)
    try:
        best_effort = {
            "controller_node": (topics.JOINT_STATES, topics.LOAD_PRESSURE, topics.SPOOL),
            "plant_sim_node": (topics.SERVOVALVE_COMMAND,),
        }
        for node, subscribed in best_effort.items():
            for topic in subscribed:
                infos = ros_probe.node.get_subscriptions_info_by_topic(topic.resolve())
                policies = [i.qos_profile.reliability for i in infos if i.node_name == node]
                assert policies == [ReliabilityPolicy.BEST_EFFORT], (node, topic.name, policies)
        time.sleep(1.0)
        proc.send_signal(sig)
        try:
            output, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired as err:
            stuck = _still_running([proc.pid, *children], tmp_path / layout)
            raise AssertionError(f"eh-bringup still running 60 s after {sig.name}\n{stuck}") from err
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for pid in children:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert proc.returncode == 128 + sig, output
    assert f"{sig.name}: every node stopped" in output
    assert not [pid for pid in children if _alive(pid)], "a node outlived eh-bringup"
    # A closed bag (bag_info refuses an unclosed one) with the commands of the second the loop ran (loose:
    # see the test above).
    assert _commands_in(bag) > 100, "the bag was not closed with the run's commands"
