"""The harvester's systemd unit (src/eh_bringup/systemd/eh-loop.service): keys, install, systemd-analyze."""

from __future__ import annotations

import configparser
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
UNIT = ROOT / "src" / "eh_bringup" / "systemd" / "eh-loop.service"


def parse_unit(path: Path) -> configparser.ConfigParser:
    """The unit as INI sections (systemd allows repeated keys: the last one wins here)."""
    parser = configparser.ConfigParser(
        strict=False,
        interpolation=None,
        delimiters=("=",),
        comment_prefixes=("#", ";"),
        empty_lines_in_values=False,
    )
    parser.optionxform = str  # type: ignore[assignment,method-assign]  # systemd keys are case-sensitive
    parser.read(path, encoding="utf-8")
    return parser


def test_unit_sections_and_keys() -> None:
    unit = parse_unit(UNIT)
    assert set(unit.sections()) == {"Unit", "Service", "Install"}
    assert int(unit["Unit"]["StartLimitBurst"]) >= 1
    assert int(unit["Unit"]["StartLimitIntervalSec"]) > 0
    service = unit["Service"]
    assert service["KillSignal"] == "SIGTERM"
    assert float(service["TimeoutStopSec"]) > 0
    # always: the launch file shuts the loop down when one process dies and ros2 launch exits 0 then.
    assert service["Restart"] == "always"
    assert int(service["LimitRTPRIO"]) >= 50  # the cycle and executor threads ask for SCHED_FIFO 50
    assert unit["Install"]["WantedBy"] == "multi-user.target"
    command = service["ExecStart"]
    assert "ros2 launch eh_bringup eh_loop.launch.xml" in command
    assert "use_sim:=false" in command  # the hardware driver publishes the sensors
    assert "mode:=realtime" in command
    assert "exec ros2" in command  # ros2 launch is the main process that gets the SIGTERM
    # The workspace is sourced from a variable the unit or its EnvironmentFile sets.
    assert "install/setup.bash" in command
    text = UNIT.read_text(encoding="utf-8")
    env = dict(re.findall(r"^Environment=(\w+)=(.*)$", text, flags=re.MULTILINE))
    for name in re.findall(r"\$\{?(\w+)", command):
        assert name in env, f"ExecStart uses ${name}, which the unit does not set"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] in {"LOCALHOST", "SUBNET"}


def test_launch_arguments_in_the_unit_exist() -> None:
    """Every name:=value of ExecStart is an arg of the launch file."""
    launch = (ROOT / "src" / "eh_bringup" / "launch" / "eh_loop.launch.xml").read_text(encoding="utf-8")
    args = set(re.findall(r'<arg name="(\w+)"', launch))
    used = re.findall(r"(\w+):=", parse_unit(UNIT)["Service"]["ExecStart"])
    assert used
    assert set(used) <= args


def test_unit_installed_with_the_share_files() -> None:
    setup = (ROOT / "src" / "eh_bringup" / "setup.py").read_text(encoding="utf-8")
    assert "(f'share/{PACKAGE}/systemd', glob('systemd/*.service'))" in setup


def test_systemd_analyze_verify_accepts_the_unit(tmp_path: Path) -> None:
    analyze = shutil.which("systemd-analyze")
    if analyze is None:
        pytest.skip("systemd-analyze is not installed on this machine")
    copy = tmp_path / UNIT.name
    copy.write_text(UNIT.read_text(encoding="utf-8"), encoding="utf-8")
    result = subprocess.run(
        [analyze, "verify", str(copy)], check=False, capture_output=True, text=True, timeout=60
    )
    # Only messages about this unit count (verify also reports on unrelated units of the host).
    own = [line for line in (result.stdout + result.stderr).splitlines() if UNIT.name in line]
    assert result.returncode == 0, result.stderr
    assert not own, own


def test_systemd_analyze_rejects_a_broken_unit(tmp_path: Path) -> None:
    """The check above can fail: a unit with an unknown key is reported."""
    analyze = shutil.which("systemd-analyze")
    if analyze is None:
        pytest.skip("systemd-analyze is not installed on this machine")
    broken = tmp_path / UNIT.name
    broken.write_text(UNIT.read_text(encoding="utf-8").replace("KillSignal=", "KillSignl="), encoding="utf-8")
    result = subprocess.run(
        [analyze, "verify", str(broken)], check=False, capture_output=True, text=True, timeout=60
    )
    assert "KillSignl" in result.stdout + result.stderr


def test_a_dead_process_ends_the_launch_so_the_unit_restarts_the_loop() -> None:
    """Each launched node ends the launch when it exits (on_exit="shutdown", launch's only supported
    value), and the unit restarts whatever the exit status: ros2 launch exits 0 after that shutdown,
    which Restart=on-failure would leave stopped."""
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "src" / "eh_bringup" / "launch" / "eh_loop.launch.xml").getroot()
    nodes = list(root.iter("node"))
    assert nodes
    for node in nodes:
        assert node.get("on_exit") == "shutdown", f"{node.get('exec')} does not end the launch when it dies"
    assert parse_unit(UNIT)["Service"]["Restart"] == "always"
