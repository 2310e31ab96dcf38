<?xml version="1.0"?>
<!--
  The EH rig as a ros2_control machine (example for a real Jazzy machine; docs/driver-guide.md,
  "A rig with ros2_control"). A hydraulic cylinder (joint piston: rod position x1 [m], velocity x2
  [m/s], effort = the load force P_L * piston area [N]), its servovalve's spool (joint spool: x4 [m],
  x5 [m/s]) and the valve input (joint servovalve: the command u [-] of the loop, through its position
  command interface). mock_components/GenericSystem is the hardware, so the controller manager starts
  without a rig (every command is mirrored to its state); a real rig names its own SystemInterface
  plugin here with the same joints and interfaces.
  Stroke and limits: +-0.1 m, 1.31 m/s (the no-load velocity at full valve opening), 5000 N.
-->
<robot name="eh_rig">
  <link name="world"/>
  <link name="cylinder_body"/>
  <link name="rod"/>
  <link name="spool_link"/>
  <link name="valve_input"/>
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="cylinder_body"/>
  </joint>
  <joint name="piston" type="prismatic">
    <parent link="cylinder_body"/>
    <child link="rod"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.1" velocity="1.31" effort="5000.0"/>
  </joint>
  <joint name="spool" type="prismatic">
    <parent link="cylinder_body"/>
    <child link="spool_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.05" velocity="10.0" effort="100.0"/>
  </joint>
  <joint name="servovalve" type="prismatic">
    <parent link="cylinder_body"/>
    <child link="valve_input"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" velocity="1000.0" effort="1.0"/>
  </joint>

  <ros2_control name="eh_rig" type="system">
    <hardware>
      <plugin>mock_components/GenericSystem</plugin>
    </hardware>
    <joint name="piston">
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
    <joint name="spool">
      <state_interface name="position"/>
      <state_interface name="velocity"/>
    </joint>
    <joint name="servovalve">
      <command_interface name="position">
        <param name="min">-1.0</param>
        <param name="max">1.0</param>
      </command_interface>
      <state_interface name="position"/>
    </joint>
  </ros2_control>
</robot>
