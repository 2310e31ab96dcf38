# The controller manager of the EH rig (example for a real Jazzy machine, with eh_rig.urdf;
# docs/driver-guide.md, "A rig with ros2_control"). Keys as documented in ros-controls/ros2_controllers
# (branch jazzy): joint_state_broadcaster/src/joint_state_broadcaster_parameters.yaml and
# forward_command_controller/src/forward_command_controller_parameters.yaml; the controller manager's
# update_rate and <controller>.type as in ros-controls/ros2_control controller_manager/doc/userdoc.rst.
controller_manager:
  ros__parameters:
    update_rate: 1000  # [Hz] the loop's control rate

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    valve_controller:
      type: forward_command_controller/ForwardCommandController

joint_state_broadcaster:
  ros__parameters:
    use_local_topics: false  # /joint_states, as the loop's map (eh_rig_map.yaml) reads it

# /valve_controller/commands, std_msgs/Float64MultiArray, data = [u]: the loop's command.
valve_controller:
  ros__parameters:
    joints:
      - servovalve
    interface_name: position
