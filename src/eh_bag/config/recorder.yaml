# Parameters of recorder_node (ROS 2 params file): `ros2 run eh_bag recorder_node --ros-args
# --params-file recorder.yaml`. Read once at start. The recorder records every contract topic
# (eh_msgs_py.topics) plus /diagnostics, and /clock when record_clock is true, into a rosbag2 bag
# folder with MCAP storage. It never overwrites a bag: an existing output folder is an error.
# Topics are recorded under the node's namespace: add `-r __ns:=/eh` (eh-bringup and the launch file do).
/**/recorder_node:
  ros__parameters:
    output: ""                # bag folder; empty: bags/<YYYYmmdd-HHMMSS> under the working directory
    record_clock: false       # also record /clock (lockstep simulation)
    split_duration_s: 0.0     # [s] start a new part NAME_<n>.mcap after this long; 0: never
    split_size_bytes: 0       # [B] start a new part at this size; 0: never
    compression: zstd         # chunk compression: none, zstd or lz4
    fifo_priority: 0          # SCHED_FIFO priority of all the recorder's threads when permitted; 0: off
    flush_period_s: 0.5       # [s] close a chunk at least this often: the most a SIGKILL loses
