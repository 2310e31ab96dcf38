<!--
  The EH tracking loop on a real Jazzy machine:

    ros2 launch eh_bringup eh_loop.launch.xml                      # real time, simulator, recorder
    ros2 launch eh_bringup eh_loop.launch.xml use_sim:=false       # a hardware driver runs instead
    ros2 launch eh_bringup eh_loop.launch.xml mode:=lockstep       # deterministic, as fast as possible
    ros2 launch eh_bringup eh_loop.launch.xml layout:=processes    # every node a process of its own
    ros2 launch eh_bringup eh_loop.launch.xml use_sim:=false ros2_control:=MAP.yaml  # a ros2_control rig
  (share/eh_bringup/ros2_control/eh_rig.launch.xml starts an example rig with this loop.)
  (eh-bringup layout driver, the simulator as a stand-in driver in its own process, has no launch
  counterpart: on the rig the driver is launched by its own package, with use_sim:=false here.)

  Every node runs in the namespace `namespace` (default eh: the topics are /eh/joint_states ...; the
  params file's sections are /**/<node> so they apply in any namespace), as eh-bringup pushes
  `-r __ns:=/eh`.
  Parameters come from eh_bringup/config/<mode>.yaml (one ROS params file, a section per node);
  pass params_file:=... to use another. `eh-bringup run` starts the same processes and nodes
  (tests/test_launch_files.py checks it). Lockstep needs the simulator: it owns time.
  Every node has on_exit="shutdown": when one process of the loop ends (a crash, a SIGKILL), the
  launch stops the others and ends too, as eh-bringup does, and a supervisor (the systemd unit,
  Restart=always) starts the whole loop again; a loop running on with a dead container or recorder
  would look alive and do nothing. ros2 launch exits 0 after such a shutdown (ros2/launch#780).
-->
<launch>
  <arg name="mode" default="realtime" description="time mode: realtime or lockstep"/>
  <arg name="use_sim" default="true" description="start the plant simulator (false: a hardware driver publishes the sensors)"/>
  <arg name="record" default="true" description="record every contract topic to a bag under bags/"/>
  <arg name="namespace" default="eh" description="namespace of the loop's topics (/eh/joint_states ...); the nodes' names are relative, so another namespace runs a second loop beside this one (/clock and /diagnostics stay global)"/>
  <arg name="params_file" default="$(find-pkg-share eh_bringup)/config/$(var mode).yaml" description="ROS params file of the nodes"/>
  <!-- The project's Fast DDS profile (user data over UDP, no shared-memory ports: issue 11); a profile
       file already named in FASTRTPS_DEFAULT_PROFILES_FILE wins. -->
  <arg name="dds_profile" default="$(env FASTRTPS_DEFAULT_PROFILES_FILE $(find-pkg-share eh_msgs_py)/config/fastdds.xml)" description="Fast DDS XML profile file of every node"/>
  <set_env name="FASTRTPS_DEFAULT_PROFILES_FILE" value="$(var dds_profile)"/>
  <set_env name="FASTDDS_DEFAULT_PROFILES_FILE" value="$(var dds_profile)"/>

  <arg name="urdf" default="" description="URDF of the rig: published latched on robot_description (the controller's stroke and speed limits); empty: the controller's joint_limits parameters (the paper's cylinder)"/>
  <node namespace="$(var namespace)" pkg="eh_bringup" exec="robot_description_publisher" name="robot_description_publisher" output="screen" on_exit="shutdown" unless="$(eval '\'$(var urdf)\' == \'\'')">
    <param name="urdf_file" value="$(var urdf)"/>
  </node>

  <arg name="ros2_control" default="" description="a ros2_control rig instead of a contract driver: the YAML map of its /joint_states and command topic (eh_bringup/ros2_control/eh_rig_map.yaml; with use_sim:=false, real time, layout composed)"/>
  <let name="ros2_control_args" value="$(eval '\' --ros2-control $(var ros2_control)\' if \'$(var ros2_control)\' else \'\'')"/>

  <arg name="layout" default="composed" description="composed: the loop's nodes in one container process (with the simulator, a fixed read-update-write order each period); processes: one process per node"/>
  <!-- The container hosts the loop's nodes; the recorder too when it hosts the simulator (lockstep: no
       step missed at several times real time; real time: the container publishes to no other process),
       beside it when the plant is a driver elsewhere (eh_bringup.bringup.process_set: the same split). -->
  <let name="composed" value="$(eval '\'$(var layout)\' == \'composed\'')"/>
  <let name="recorder_inside" value="$(eval '$(var composed) and \'$(var use_sim)\' == \'true\' and \'$(var record)\' == \'true\'')"/>
  <!-- Real time with the plant in another process (use_sim:=false: a hardware driver; or layout:=processes):
       config/driver.yaml over the preset (the delay-compensating law); else the preset once more. -->
  <let name="plant_elsewhere" value="$(eval '\'$(var mode)\' == \'realtime\' and (\'$(var use_sim)\' != \'true\' or not $(var composed))')"/>
  <let name="driver_params" value="$(eval '\'$(find-pkg-share eh_bringup)/config/driver.yaml\' if $(var plant_elsewhere) else \'$(var params_file)\'')"/>
  <let name="container_nodes" value="$(eval '\',\'.join(kind for kind, on in ((\'recorder\', $(var recorder_inside)), (\'controller\', True), (\'reference\', True), (\'simulator\', \'$(var use_sim)\' == \'true\')) if on)')"/>

  <node namespace="$(var namespace)" pkg="eh_bringup" exec="container" args="--nodes $(var container_nodes)$(var ros2_control_args)" output="screen" on_exit="shutdown" if="$(var composed)">
    <param from="$(var params_file)"/>
    <param from="$(var driver_params)"/>
  </node>
  <node namespace="$(var namespace)" pkg="eh_bag" exec="recorder_node" name="recorder_node" output="screen" on_exit="shutdown" if="$(eval '\'$(var record)\' == \'true\' and not $(var recorder_inside)')">
    <param from="$(var params_file)"/>
    <!-- A ros2_control rig: its own topics are recorded beside the contract's (empty: none). -->
    <param name="ros2_control_file" value="$(var ros2_control)" type="str"/>
  </node>
  <node namespace="$(var namespace)" pkg="eh_controller" exec="controller_node" name="controller_node" output="screen" on_exit="shutdown" unless="$(var composed)">
    <param from="$(var params_file)"/>
    <param from="$(var driver_params)"/>
  </node>
  <node namespace="$(var namespace)" pkg="eh_reference" exec="reference_node" name="reference_node" output="screen" on_exit="shutdown" unless="$(var composed)">
    <param from="$(var params_file)"/>
  </node>
  <node namespace="$(var namespace)" pkg="eh_plant_sim" exec="plant_sim_node" name="plant_sim_node" output="screen" on_exit="shutdown" if="$(eval '\'$(var use_sim)\' == \'true\' and not $(var composed)')">
    <param from="$(var params_file)"/>
  </node>
</launch>
