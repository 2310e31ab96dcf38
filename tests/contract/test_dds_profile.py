"""The project's Fast DDS profile (issue 11): installed, applied to every process, and it keeps SHM off.

With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps adds a shared-memory transport whose port
health check can block a publisher for 1 s after a peer's SIGKILL (docs/faults.md). The profile sends
user data over UDPv4 only; the real-process test checks that a node started the way ``ros2 run``
starts it maps no ``fastrtps_port`` segment, and that one with a profile of the user's own (which
wins) does.
"""

from __future__ import annotations

import ast
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from helpers import wait_until

from eh_bringup.bringup import REFERENCE, RunOptions, build_params
from eh_bringup.processes import ProcessGroup, ros_argv, write_params_file
from eh_msgs_py.runtime.environment import (
    DDS_PROFILE_VARIABLES,
    dds_profile_env,
    dds_profile_path,
    lease_domain,
    local_ros_env,
)

ROOT = Path(__file__).resolve().parents[2]
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
USER_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="user_default" is_default_profile="true"><rtps/></participant>
</profiles>
"""


def test_profile_is_shipped_and_sends_user_data_over_udp_only() -> None:
    path = dds_profile_path()
    assert path == ROOT / "src" / "eh_msgs_py" / "config" / "fastdds.xml"
    root = ET.parse(path).getroot()
    (participant,) = root.iter(f"{NS}participant")
    assert participant.get("is_default_profile") == "true"
    locators = list(participant.iter(f"{NS}locator"))
    assert locators, "no default unicast locator"
    assert all([child.tag for child in loc] == [f"{NS}udpv4"] for loc in locators)
    # setup.py installs config/*.xml into share/eh_msgs_py/config.
    setup = ast.parse((ROOT / "src" / "eh_msgs_py" / "setup.py").read_text(encoding="utf-8"))
    globs = [n.value for n in ast.walk(setup) if isinstance(n, ast.Constant) and n.value == "config/*.xml"]
    assert globs


def test_helper_sets_both_variables_and_a_users_profile_wins() -> None:
    env: dict[str, str] = {"PATH": "/bin"}
    assert dds_profile_env(env) is env
    assert [env[name] for name in DDS_PROFILE_VARIABLES] == [str(dds_profile_path())] * 2
    for name in DDS_PROFILE_VARIABLES:
        own = {name: "/etc/my_profile.xml"}
        assert dds_profile_env(dict(own)) == own
    child = local_ros_env(42, base={"PATH": "/bin"}, force=True)
    assert child["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile_path())
    kept = local_ros_env(42, base={"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/my_profile.xml"}, force=True)
    assert kept["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/my_profile.xml"
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in kept


def test_the_test_process_and_the_launch_file_use_it() -> None:
    # conftest.py applies it before any rclpy.init of the in-process probes.
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(dds_profile_path())
    launch = (ROOT / "src" / "eh_bringup" / "launch" / "eh_loop.launch.xml").read_text(encoding="utf-8")
    root = ET.fromstring(launch)
    profile = next(a for a in root.iter("arg") if a.get("name") == "dds_profile").get("default", "")
    assert "$(find-pkg-share eh_msgs_py)/config/fastdds.xml" in profile
    assert profile.startswith("$(env FASTRTPS_DEFAULT_PROFILES_FILE ")
    set_env = {e.get("name"): e.get("value") for e in root.iter("set_env")}
    assert set_env == dict.fromkeys(DDS_PROFILE_VARIABLES, "$(var dds_profile)")


def _shm_ports(pid: int) -> set[str]:
    with open(f"/proc/{pid}/maps", encoding="utf-8") as maps:
        return {line.split()[-1] for line in maps if "/fastrtps_port" in line}


@pytest.mark.ros
def test_node_started_like_ros2_run_opens_no_shm_port(ros_env: dict[str, str], tmp_path: Path) -> None:
    params = write_params_file(
        tmp_path / "params.yaml", build_params(RunOptions(mode="realtime", record=False), tmp_path, None)
    )
    argv = ros_argv(REFERENCE.executable, [params])
    bare = {k: v for k, v in ros_env.items() if k not in DDS_PROFILE_VARIABLES}
    user = tmp_path / "user_profile.xml"
    user.write_text(USER_PROFILE, encoding="utf-8")
    # The control runs in a domain of its own: a profiled process still opens the SHM ports that an
    # unprofiled peer announces (docs/faults.md: why every process of the domain needs the profile).
    with (
        lease_domain() as other,
        ProcessGroup(bare, tmp_path / "bare") as plain,
        ProcessGroup(
            {**bare, "ROS_DOMAIN_ID": str(other.domain_id), "FASTRTPS_DEFAULT_PROFILES_FILE": str(user)},
            tmp_path / "user",
        ) as own,
    ):
        # No variable set: start_node must apply the profile itself before rclpy.init.
        node = plain.start(REFERENCE.name, argv)
        control = own.start(REFERENCE.name, argv)
        # The user's profile (no locator list) wins and leaves rmw's SHM transport on: port segments.
        assert wait_until(lambda: bool(_shm_ports(control.pid)), 30.0), "control process mapped no SHM port"
        assert wait_until(lambda: "mode=" in node.log_text(), 30.0), node.log_text()
        assert node.running()
        assert _shm_ports(node.pid) == set(), node.pid
    assert _shm_ports(os.getpid()) == set()
