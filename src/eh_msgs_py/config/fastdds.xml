<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the EH tracking stack (issue 11): user data over UDPv4, never shared memory.

  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps gives every participant a shared-memory
  transport besides UDPv4, and data between processes of one machine then travels through SHM ports
  in /dev/shm. A process that opens such a port (a writer's publish(), after a peer died or restarted)
  runs the port's health check in its own thread: up to 1 s (healthy_check_timeout_ms) while a
  listener of the port looks frozen, which a SIGKILLed or stopped peer's listener does. That was the
  1 s stall of the controller after the simulator's SIGKILL (docs/faults.md).

  A default unicast locator list of UDPv4 alone makes the participants announce, and so receive,
  user data on UDPv4 only: no SHM port is opened, the health check never runs. The locator has no
  address: every interface, as without this file, so a driver on another computer (with discovery
  opened up for it) still reaches the nodes. Discovery is left to rmw (ROS_AUTOMATIC_DISCOVERY_RANGE).

  Every process the project starts gets this file through FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x)
  and FASTDDS_DEFAULT_PROFILES_FILE (3.x), see eh_msgs_py.runtime.environment.dds_profile_env; a profile file
  already named in the environment wins.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="eh_udp_data" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator><udpv4/></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
