"""Domain leases are exclusive and the environment stays on loopback."""

from __future__ import annotations

from eh_msgs_py.runtime.environment import lease_domain, local_ros_env


def test_concurrent_leases_get_distinct_domains() -> None:
    with lease_domain() as first, lease_domain() as second:
        assert first.domain_id != second.domain_id
        assert 0 < first.domain_id <= 232


def test_released_domain_can_be_leased_again() -> None:
    lease = lease_domain()
    domain = lease.domain_id
    lease.close()
    with lease_domain(preferred=domain) as again:
        assert again.domain_id == domain


def test_env_defaults_to_localhost_and_keeps_overrides() -> None:
    env = local_ros_env(42, base={"PATH": "/bin"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["ROS_DOMAIN_ID"] == "42"
    robot = local_ros_env(42, base={"ROS_DOMAIN_ID": "7", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert robot["ROS_DOMAIN_ID"] == "7"
    assert robot["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    forced = local_ros_env(42, base={"ROS_DOMAIN_ID": "7"}, force=True)
    assert forced["ROS_DOMAIN_ID"] == "42"
