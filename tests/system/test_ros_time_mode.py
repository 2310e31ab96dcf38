"""The time mode follows use_sim_time, the ROS convention; contradictions are refused at start.

A follower (controller, reference) with ``mode`` unset runs lockstep when
``use_sim_time`` is true, real time otherwise; the simulator owns time and
never follows /clock. The console scripts run as a user runs them
(``ros2 run PKG EXE --ros-args -p ...``): a contradiction is exit status 2
and one line naming the parameter.
"""

from __future__ import annotations

import subprocess

import pytest

from eh_bringup.processes import executable
from eh_msgs_py.params import ParameterError
from eh_msgs_py.validation import resolve_time_mode

START_TIMEOUT_S = 120.0


@pytest.mark.parametrize(
    ("mode", "use_sim_time", "owns_time", "resolved"),
    [
        ("", True, False, "lockstep"),
        ("", False, False, "realtime"),
        ("lockstep", True, False, "lockstep"),
        ("lockstep", False, False, "lockstep"),  # steps key on the sample stamps; the clock is the system's
        ("realtime", False, False, "realtime"),
        ("", False, True, "realtime"),
        ("lockstep", False, True, "lockstep"),
    ],
)
def test_the_mode_a_node_runs(mode: str, use_sim_time: bool, owns_time: bool, resolved: str) -> None:
    assert resolve_time_mode(mode, use_sim_time, owns_time=owns_time) == resolved


@pytest.mark.parametrize(
    ("mode", "use_sim_time", "owns_time", "fragment"),
    [
        ("realtime", True, False, "mode: realtime with use_sim_time: true"),
        ("", True, True, "use_sim_time: the simulator owns time"),
        ("lockstep", True, True, "use_sim_time: the simulator owns time"),
        ("fast", False, False, "mode: 'fast' is not one of lockstep, realtime"),
    ],
)
def test_contradictions_are_refused(mode: str, use_sim_time: bool, owns_time: bool, fragment: str) -> None:
    with pytest.raises(ParameterError, match=fragment):
        resolve_time_mode(mode, use_sim_time, owns_time=owns_time)


@pytest.mark.ros
@pytest.mark.parametrize(
    ("node", "args", "fragment"),
    [
        ("plant_sim_node", ["-p", "use_sim_time:=true"], "use_sim_time: the simulator owns time"),
        (
            "controller_node",
            ["-p", "use_sim_time:=true", "-p", "mode:=realtime"],
            "mode: realtime with use_sim_time: true",
        ),
    ],
)
def test_a_node_started_with_a_contradiction_exits_2_with_one_line(
    node: str, args: list[str], fragment: str, ros_env: dict[str, str]
) -> None:
    proc = subprocess.run(
        [executable(node), "--ros-args", *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT_S,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert [line for line in proc.stderr.splitlines() if fragment in line] != [], proc.stderr[-2000:]
    assert len([line for line in proc.stderr.splitlines() if "use_sim_time" in line]) == 1, proc.stderr


@pytest.mark.ros
@pytest.mark.parametrize(("use_sim_time", "mode"), [(True, "lockstep"), (False, "realtime")])
def test_use_sim_time_alone_sets_a_followers_mode(use_sim_time: bool, mode: str, ros_domain: int) -> None:
    """``-p use_sim_time:=true`` alone makes the controller and the reference lockstep followers."""
    import rclpy
    import rclpy.utilities
    from rclpy.clock import ROSClock

    from eh_controller.node import ControllerNode
    from eh_reference.node import ReferenceNode

    rclpy.init(args=["--ros-args", "-p", f"use_sim_time:={str(use_sim_time).lower()}"], domain_id=ros_domain)
    nodes: list[ControllerNode | ReferenceNode] = []
    try:
        nodes = [ControllerNode(), ReferenceNode()]
        assert [n.mode for n in nodes] == [mode, mode]
        # Lockstep on sim time: the clock is rclpy's TimeSource's, at 0 until a /clock arrives.
        clocks = [n.get_clock() for n in nodes]
        assert all(isinstance(c, ROSClock) and c.ros_time_is_active is use_sim_time for c in clocks)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.utilities.try_shutdown()
