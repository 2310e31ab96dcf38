<!--
  The EH tracking loop on a real Jazzy machine:

    ros2 launch eh_bringup eh_loop.launch.xml                      # real time, simulator, recorder
    ros2 launch eh_bringup eh_loop.launch.xml use_sim:=false       # a hardware driver runs instead
    ros2 launch eh_bringup eh_loop.launch.xml mode:=lockstep       # deterministic, as fast as possible

  Parameters come from eh_bringup/config/<mode>.yaml (one ROS params file, a section per node);
  pass params_file:=... to use another. `eh-bringup run` starts the same set of nodes
  (tests/test_launch_files.py checks it). Lockstep needs the simulator: it owns time.
-->
<launch>
  <arg name="mode" default="realtime" description="time mode: realtime or lockstep"/>
  <arg name="use_sim" default="true" description="start the plant simulator (false: a hardware driver publishes the sensors)"/>
  <arg name="record" default="true" description="record every contract topic to a bag under bags/"/>
  <arg name="params_file" default="$(find-pkg-share eh_bringup)/config/$(var mode).yaml" description="ROS params file of the nodes"/>
  <!-- The project's Fast DDS profile (user data over UDP, no shared-memory ports: issue 11); a profile
       file already named in FASTRTPS_DEFAULT_PROFILES_FILE wins. -->
  <arg name="dds_profile" default="$(env FASTRTPS_DEFAULT_PROFILES_FILE $(find-pkg-share eh_msgs_py)/config/fastdds.xml)" description="Fast DDS XML profile file of every node"/>
  <set_env name="FASTRTPS_DEFAULT_PROFILES_FILE" value="$(var dds_profile)"/>
  <set_env name="FASTDDS_DEFAULT_PROFILES_FILE" value="$(var dds_profile)"/>

  <node pkg="eh_bag" exec="recorder_node" name="recorder_node" output="screen" if="$(var record)">
    <param from="$(var params_file)"/>
  </node>
  <node pkg="eh_controller" exec="controller_node" name="controller_node" output="screen">
    <param from="$(var params_file)"/>
  </node>
  <node pkg="eh_reference" exec="reference_node" name="reference_node" output="screen">
    <param from="$(var params_file)"/>
  </node>
  <node pkg="eh_plant_sim" exec="plant_sim_node" name="plant_sim_node" output="screen" if="$(var use_sim)">
    <param from="$(var params_file)"/>
  </node>
</launch>
