"""The controller as a managed (lifecycle) node, driven over its real lifecycle services (issue 14.3).

A real-time loop (reference and simulator as usual) with the controller
started ``autostart: false``: the test walks it through every transition
with lifecycle_msgs ChangeState / GetState and checks the commands on the
wire: none while unconfigured or inactive, commands (the law engaged) while
active, the safe command once on deactivate and nothing after it, again
after a second activation, back to unconfigured on cleanup, finalized on
shutdown. Shutdown from active too: the controller's last command is the
safe one and nothing follows; the simulator stops publishing. The
simulator centres the valve on deactivate, seen on its spool topic after a
reactivation without commands.
"""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from helpers import RosProbe, wait_until
from lifecycle_msgs.msg import State, Transition  # type: ignore[import-untyped]
from lifecycle_msgs.srv import ChangeState, GetState  # type: ignore[import-untyped]
from sensor_msgs.msg import JointState

from eh_bringup.bringup import CONTROLLER, REFERENCE, SIMULATOR, RunOptions, build_params
from eh_bringup.processes import ProcessGroup, executable, ros_argv, write_params_file
from eh_msgs_py import conversions as conv
from eh_msgs_py import topics
from eh_msgs_py.qos import CONTROL_QOS
from eh_msgs_py.samples import Command

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODE = topics.DEFAULT_NAMESPACE + "/controller_node"


class Lifecycle:
    """Clients of one node's lifecycle services on the probe."""

    def __init__(self, probe: RosProbe, node: str) -> None:
        self._probe = probe
        self._node = node
        # The first call waits for the services (the node's start-up).
        self.state(timeout=60.0)

    def state(self, timeout: float = 10.0) -> int:
        # GetState is idempotent: asked again when the answer does not come (RosProbe.call).
        response = self._probe.call(
            GetState, f"{self._node}/get_state", GetState.Request(), timeout, attempts=3
        )
        return int(response.current_state.id)

    def change(self, transition: int) -> bool:
        request = ChangeState.Request()
        request.transition.id = transition
        return bool(
            self._probe.call(ChangeState, f"{self._node}/change_state", request, timeout=30.0).success
        )


def _efforts(received: Any, since: float) -> list[float]:
    return [float(m.effort[0]) for m in received.since(since)]


def test_every_transition_over_the_lifecycle_services(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    params = build_params(
        RunOptions(
            mode="realtime",
            record=False,
            node_params={CONTROLLER.name: {"autostart": False, "fifo_priority": 0, "stale_timeout_s": 0.05}},
        ),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in (CONTROLLER, REFERENCE, SIMULATOR):
        ros_processes.start(node.name, ros_argv(node.executable, [path]))
    lifecycle = Lifecycle(ros_probe, NODE)

    assert lifecycle.state() == State.PRIMARY_STATE_UNCONFIGURED
    time.sleep(0.5)
    assert not commands.since(0.0), "an unconfigured controller must not command"

    assert lifecycle.change(Transition.TRANSITION_CONFIGURE)
    assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
    time.sleep(0.5)
    assert not commands.since(0.0), "an inactive controller must not command"

    for round_ in (1, 2):
        activated = time.monotonic()
        assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
        assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE

        # Active: commands flow, and the law engages (a non-zero command) once the inputs are good.
        def is_engaged(t: float = activated) -> bool:
            return any(u != 0.0 for u in _efforts(commands, t))

        assert wait_until(is_engaged, 30.0), round_
        engaged = len(_efforts(commands, activated))

        assert lifecycle.change(Transition.TRANSITION_DEACTIVATE)
        deactivated = time.monotonic()
        assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
        time.sleep(0.5)
        after = commands.since(deactivated + 0.2)
        assert not after, f"round {round_}: {len(after)} commands after deactivate"
        # The last word is the safe command, sent once.
        tail = _efforts(commands, activated)
        print(f"round {round_}: {engaged} commands while active (law engaged), last {tail[-1]}")
        assert tail[-1] == 0.0
        assert tail.count(0.0) >= 1

    assert lifecycle.change(Transition.TRANSITION_CLEANUP)
    assert lifecycle.state() == State.PRIMARY_STATE_UNCONFIGURED
    # Configure again from unconfigured works (the law is rebuilt), then shut down from inactive.
    assert lifecycle.change(Transition.TRANSITION_CONFIGURE)
    assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
    assert lifecycle.change(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert lifecycle.state() == State.PRIMARY_STATE_FINALIZED
    quiet = time.monotonic()
    time.sleep(0.3)
    assert not commands.since(quiet)


@pytest.mark.parametrize("managed", [SIMULATOR, REFERENCE], ids=lambda n: n.name)
def test_simulator_and_reference_publish_only_while_active_over_the_services(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path, managed: Any
) -> None:
    topic = topics.JOINT_STATES if managed is SIMULATOR else topics.REFERENCE
    samples = ros_probe.subscribe(JointState, topic.resolve(), CONTROL_QOS)
    params = build_params(
        RunOptions(mode="realtime", record=False, node_params={managed.name: {"autostart": False}}),
        tmp_path,
        None,
    )
    path = write_params_file(tmp_path / "params.yaml", params)
    # The reference needs the simulator's piston samples to engage from.
    for node in (SIMULATOR, REFERENCE) if managed is REFERENCE else (SIMULATOR,):
        ros_processes.start(node.name, ros_argv(node.executable, [path]))
    lifecycle = Lifecycle(ros_probe, f"{topics.DEFAULT_NAMESPACE}/{managed.name}")
    assert lifecycle.state() == State.PRIMARY_STATE_UNCONFIGURED
    assert lifecycle.change(Transition.TRANSITION_CONFIGURE)
    time.sleep(0.5)
    assert not samples.since(0.0), "an inactive simulator must not publish"
    for round_ in (1, 2):
        activated = time.monotonic()
        assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
        assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE

        def flowing(t: float = activated) -> bool:
            return len(samples.since(t)) > 100

        assert wait_until(flowing, 20.0), round_
        assert lifecycle.change(Transition.TRANSITION_DEACTIVATE)
        stopped = time.monotonic()
        time.sleep(0.5)
        assert not samples.since(stopped + 0.2), round_
    assert lifecycle.change(Transition.TRANSITION_CLEANUP)
    assert lifecycle.state() == State.PRIMARY_STATE_UNCONFIGURED
    assert lifecycle.change(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
    assert lifecycle.state() == State.PRIMARY_STATE_FINALIZED


def test_a_deactivated_simulator_centres_the_valve(ros_domain: int) -> None:
    import rclpy
    import rclpy.utilities
    from rclpy.serialization import serialize_message

    from eh_msgs_py import conversions as conv
    from eh_msgs_py.runtime.startup import bring_up
    from eh_msgs_py.samples import Command
    from eh_plant_sim.node import PlantSimNode

    rclpy.init(args=["--ros-args", "-p", "mode:=realtime"], domain_id=ros_domain)
    node = PlantSimNode()
    try:
        assert bring_up(node)
        node._on_command(serialize_message(conv.command_msg(Command(node.stamp_ns() * 1e-9, 0.004))))
        assert node.rig.arrivals, "an active simulator takes the command (applied at its sub-step)"
        node.rig.u = 0.004  # as applied
        node.trigger_deactivate()
        assert node.rig.u == 0.0
        assert not node.rig.arrivals
        # Inactive: commands are ignored, the valve stays centred.
        node._on_command(serialize_message(conv.command_msg(Command(node.stamp_ns() * 1e-9, 0.004))))
        assert node.rig.u == 0.0
        assert not node.rig.arrivals
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()


def _start(
    ros_processes: ProcessGroup, tmp_path: Path, nodes: tuple[Any, ...], node_params: dict[str, Any]
) -> None:
    """Start ``nodes`` (real time, no recorder) with ``node_params`` over the bringup's parameters."""
    params = build_params(RunOptions(mode="realtime", record=False, node_params=node_params), tmp_path, None)
    path = write_params_file(tmp_path / "params.yaml", params)
    for node in nodes:
        ros_processes.start(node.name, ros_argv(node.executable, [path]))


def test_controller_shutdown_from_active_ends_on_the_safe_command(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    controller = {"autostart": False, "fifo_priority": 0, "stale_timeout_s": 0.05}
    _start(ros_processes, tmp_path, (CONTROLLER, REFERENCE, SIMULATOR), {CONTROLLER.name: controller})
    lifecycle = Lifecycle(ros_probe, NODE)
    assert lifecycle.change(Transition.TRANSITION_CONFIGURE)
    assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
    assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE
    # The law engaged and still commanding (the newest command non-zero) when the shutdown comes.
    assert wait_until(lambda: any(u != 0.0 for u in _efforts(commands, 0.0)), 30.0)
    assert wait_until(lambda: _efforts(commands, 0.0)[-1] != 0.0, 5.0)

    requested = time.monotonic()
    assert lifecycle.change(Transition.TRANSITION_ACTIVE_SHUTDOWN)
    shut = time.monotonic()
    assert lifecycle.state() == State.PRIMARY_STATE_FINALIZED
    time.sleep(0.5)
    assert not commands.since(shut + 0.2), "a finalized controller must not command"
    tail = _efforts(commands, requested)
    print(
        f"{len(_efforts(commands, 0.0))} commands, {len(tail)} after the shutdown request, last {tail[-1:]}"
    )
    # The last word is the safe command (the law's last command was not 0).
    assert tail, "no command at all after the shutdown request (not even the safe one)"
    assert tail[-1] == 0.0


def test_simulator_centres_the_valve_on_deactivate_and_shuts_down_from_active_over_the_services(
    ros_processes: ProcessGroup, ros_probe: RosProbe, tmp_path: Path
) -> None:
    """The test's node commands an open valve; after deactivate and a reactivation with no command the
    spool goes back to the centre. command_timeout_s is long, so the simulator's own timeout cannot
    centre the valve in the test's time: only the deactivation does (a simulator that kept u, or took
    the commands sent while it was inactive, keeps the spool open)."""
    u_open, spool_open = 0.004, 0.0038  # the plant's spool position for u = 0.004 [m] (valve gain 0.947)
    spool = ros_probe.subscribe(JointState, topics.SPOOL.resolve(), CONTROL_QOS)
    command = ros_probe.publisher(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    simulator = {"autostart": False, "fifo_priority": 0, "command_timeout_s": 30.0}
    _start(ros_processes, tmp_path, (SIMULATOR,), {SIMULATOR.name: simulator})
    lifecycle = Lifecycle(ros_probe, f"{topics.DEFAULT_NAMESPACE}/{SIMULATOR.name}")
    assert lifecycle.change(Transition.TRANSITION_CONFIGURE)
    assert lifecycle.change(Transition.TRANSITION_ACTIVATE)

    sending = threading.Event()
    sending.set()
    stop = threading.Event()

    def send() -> None:
        while not stop.is_set():
            if sending.is_set():
                command.publish(conv.command_msg(Command(time.time(), u_open)))
            time.sleep(0.002)

    def positions(since: float) -> list[float]:
        return [float(m.position[0]) for m in spool.since(since)]

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        # Active: the commands open the valve.
        assert wait_until(lambda: any(abs(x - spool_open) < 1e-4 for x in positions(0.0)[-1:]), 20.0)
        assert lifecycle.change(Transition.TRANSITION_DEACTIVATE)
        assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
        opened = positions(0.0)[-1]
        # Inactive: the commands keep coming (and are ignored); then none.
        time.sleep(0.3)
        sending.clear()
        time.sleep(0.3)
        reactivated = time.monotonic()
        assert lifecycle.change(Transition.TRANSITION_ACTIVATE)
        assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE
        assert wait_until(lambda: len(positions(reactivated)) > 200, 20.0)
        after = positions(reactivated)
        print(
            f"spool {opened:.6f} m before deactivate; reactivated: first {after[0]:.6f}, last {after[-1]:.3g}"
        )
        assert abs(opened - spool_open) < 1e-4, "the commands did not open the valve"
        assert abs(after[-1]) < 1e-5, f"spool {after[-1]} m after reactivation: the valve was not centred"

        # Shutdown from active: finalized, no sample after it.
        assert lifecycle.change(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        shut = time.monotonic()
        assert lifecycle.state() == State.PRIMARY_STATE_FINALIZED
        time.sleep(0.5)
        assert not spool.since(shut + 0.2), "a finalized simulator must not publish"
    finally:
        stop.set()
        sender.join(timeout=5.0)


def test_the_composed_containers_controller_over_its_lifecycle_services(
    ros_probe: RosProbe, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """The default layout (reference, controller and simulator in one container, the ordered cycle):
    the controller deactivated over its service while the cycle runs sends the safe command and
    nothing after it (the cycle goes on; the simulator holds, then centres the valve); activated again,
    its commands flow and the law engages; twice; the run then ends as a run does (exit 0)."""
    commands = ros_probe.subscribe(JointState, topics.SERVOVALVE_COMMAND.resolve(), CONTROL_QOS)
    argv = [executable("eh-bringup"), "run", "--mode", "realtime", "--duration", "15", "--no-record"]
    argv += ["--quiet", "--run-dir", str(tmp_path / "run")]
    proc = subprocess.Popen(argv, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lifecycle = Lifecycle(ros_probe, NODE)

        def engaged_since(t: float) -> bool:
            return any(u != 0.0 for u in _efforts(commands, t))

        assert wait_until(lambda: engaged_since(0.0), 30.0), "the composed loop never engaged"
        assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE
        for round_ in (1, 2):
            assert lifecycle.change(Transition.TRANSITION_DEACTIVATE), round_
            deactivated = time.monotonic()
            assert lifecycle.state() == State.PRIMARY_STATE_INACTIVE
            time.sleep(0.5)
            after = commands.since(deactivated + 0.2)
            assert not after, f"round {round_}: {len(after)} commands after deactivate"
            assert _efforts(commands, 0.0)[-1] == 0.0, f"round {round_}: the last command is not the safe one"
            activated = time.monotonic()
            assert lifecycle.change(Transition.TRANSITION_ACTIVATE), round_
            assert lifecycle.state() == State.PRIMARY_STATE_ACTIVE

            def resumed(t: float = activated) -> bool:
                return engaged_since(t)

            assert wait_until(resumed, 10.0), f"round {round_}: no command after activate"
        output, _ = proc.communicate(timeout=90)
        assert proc.returncode == 0, output
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
