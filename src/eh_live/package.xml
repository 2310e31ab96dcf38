<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>eh_live</name>
  <version>0.2.0</version>
  <description>Live watching of the EH loop: its decimated views relayed from DDS or played from a bag over the Foxglove WebSocket protocol (eh-live), and a Foxglove layout for them.</description>
  <maintainer email="dev@eh-harvester.example">EH tracking stack developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>python3-setuptools</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>eh_msgs_py</exec_depend>
  <exec_depend>eh_bag</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-websockets-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
