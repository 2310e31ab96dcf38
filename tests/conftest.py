"""Shared fixtures of the ROS tests: a leased domain, node processes that never outlive a test, a probe.

- ``ros_env``: an environment dict for child processes, on a ROS domain
  leased for this test (``eh_msgs_py.runtime.environment``), loopback discovery only.
- ``ros_processes``: an :class:`eh_bringup.processes.ProcessGroup` in that
  environment, logs in the test's tmp dir; every process it started is
  stopped (SIGINT, bounded wait, SIGKILL of the group) when the test ends,
  passed or failed.
- ``ros_probe``: an rclpy node in the test process on the same domain, spun
  in a background thread: subscribe and record, publish, set parameters.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from helpers import RosProbe

from eh_bringup.processes import ProcessGroup
from eh_msgs_py.runtime.environment import dds_profile_env, lease_domain, local_ros_env

# Any rclpy context this test process creates stays on loopback, with the project's DDS profile
# (read by Fast DDS once, at the process's first participant: set before any rclpy.init).
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
dds_profile_env(os.environ)


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A ROS domain ID leased for this test."""
    with lease_domain() as lease:
        yield lease.domain_id


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for child ROS processes: the leased domain, loopback discovery."""
    return local_ros_env(ros_domain, force=True)


@pytest.fixture
def ros_processes(ros_env: dict[str, str], tmp_path: Path) -> Iterator[ProcessGroup]:
    """Node processes of this test; all stopped at the end, whatever happened."""
    group = ProcessGroup(ros_env, tmp_path / "logs")
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def ros_probe(ros_domain: int) -> Iterator[RosProbe]:
    """An rclpy node in the test process on the test's domain."""
    probe = RosProbe(ros_domain)
    try:
        yield probe
    finally:
        probe.close()


_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Remember the run's exit status for :func:`pytest_unconfigure`."""
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """End the test process here, with the run's exit status, before the C++ static destructors run.

    The tests' in-process rclpy contexts (RosProbe, the recorder and clock tests) leave Fast DDS
    participants that only the DomainParticipantFactory's static destructor removes at exit, and that
    destructor can deadlock: one fresh-clone `make test` (2026-12-18, 731 passed) printed its summary
    and then hung in `exit()` (gdb: `~DomainParticipantFactory` -> `~DataWriterImpl` ->
    `ResourceEvent::unregister_timer` waiting on a condition variable forever). Everything the run
    reports is written by now.
    """
    if _EXIT_STATUS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
