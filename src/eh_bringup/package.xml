<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>eh_bringup</name>
  <version>0.2.0</version>
  <description>Bringup of the EH tracking loop: offline closed loop (eh-sim), multi-process bringup, launch files, presets, benchmarks.</description>
  <maintainer email="dev@eh-harvester.example">EH tracking stack developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>python3-setuptools</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>eh_msgs_py</exec_depend>
  <exec_depend>eh_plant_sim</exec_depend>
  <exec_depend>eh_reference</exec_depend>
  <exec_depend>eh_controller</exec_depend>
  <exec_depend>eh_bag</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-websockets-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-urdfdom-py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
