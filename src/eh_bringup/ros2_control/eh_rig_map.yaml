# The loop's map of the EH rig's ros2_control topics (eh-bringup run --mode realtime --no-sim
# --ros2-control FILE, ros2 launch eh_bringup eh_loop.launch.xml use_sim:=false ros2_control:=FILE);
# every key is optional, these are the defaults (eh_msgs_py/ros2_control.py, docs/driver-guide.md).
joint_states_topic: /joint_states           # joint_state_broadcaster's
joint_states_qos: best_effort               # matches the broadcaster (reliable) and a best-effort relay
piston_joint: piston                        # position x1 [m], velocity x2 [m/s] (NaN/absent: estimated)
spool_joint: spool                          # position x4 [m], velocity x5 [m/s]
pressure: effort                            # P_L = piston effort / piston_area; or a FluidPressure topic
command_topic: /valve_controller/commands   # forward_command_controller 'valve_controller'
command_type: Float64MultiArray             # data = [u]; JointState: command_joint's command_field
