<!--
  The EH loop on a rig that runs ros2_control (example for a real Jazzy machine; docs/driver-guide.md,
  "A rig with ros2_control"):

    ros2 launch $(ros2 pkg prefix eh_bringup)/share/eh_bringup/ros2_control/eh_rig.launch.xml
    ros2 launch .../eh_rig.launch.xml urdf:=my_rig.urdf controllers:=my_controllers.yaml map:=my_map.yaml

  Starts robot_state_publisher with the rig's URDF (the controller manager takes it from the
  /robot_description topic in Jazzy), ros2_control_node with controllers.yaml (update_rate 1000,
  joint_state_broadcaster, forward_command_controller valve_controller), the spawners of the two
  controllers, and the loop (eh_loop.launch.xml use_sim:=false ros2_control:=MAP) in real time. The
  example URDF's hardware is mock_components/GenericSystem: it starts without a rig (its piston does
  not move; the loop's watchdog and commands can be watched); a rig names its own plugin there.
  Needs the apt packages ros-jazzy-ros2-control, ros-jazzy-ros2-controllers and
  ros-jazzy-robot-state-publisher (not pip: the rest of the stack does not need them).
-->
<launch>
  <arg name="urdf" default="$(find-pkg-share eh_bringup)/ros2_control/eh_rig.urdf" description="the rig's URDF with its ros2_control tag"/>
  <arg name="controllers" default="$(find-pkg-share eh_bringup)/ros2_control/controllers.yaml" description="the controller manager's parameters"/>
  <arg name="map" default="$(find-pkg-share eh_bringup)/ros2_control/eh_rig_map.yaml" description="the loop's map of the rig's topics (eh_msgs_py.ros2_control)"/>
  <arg name="record" default="true" description="record the contract's and the rig's topics to a bag under bags/"/>

  <node pkg="robot_state_publisher" exec="robot_state_publisher" output="screen">
    <param name="robot_description" value="$(command 'cat $(var urdf)')" type="str"/>
  </node>
  <node pkg="controller_manager" exec="ros2_control_node" output="screen">
    <param from="$(var controllers)"/>
  </node>
  <node pkg="controller_manager" exec="spawner" args="joint_state_broadcaster valve_controller --controller-manager /controller_manager" output="screen"/>

  <include file="$(find-pkg-share eh_bringup)/launch/eh_loop.launch.xml">
    <arg name="mode" value="realtime"/>
    <arg name="use_sim" value="false"/>
    <arg name="record" value="$(var record)"/>
    <arg name="ros2_control" value="$(var map)"/>
  </include>
</launch>
