# Defaults of mcap_record (also usable as --ros-args --params-file).
# `topics` / `exclude_topics` (string lists) are unset by default = record every topic;
# set e.g.  topics: [joint_states, joint_setpoint]  (relative names resolve in the node namespace).
/**:
  ros__parameters:
    output: ''                 # '' -> raptor_<UTC time>.mcap in the working directory
    max_file_duration: 0.0     # s; > 0: a rosbag2 bag directory (output), a new file every this many s
    discovery_period: 0.5      # s, graph scan for new topics
    flush_period: 0.5          # s, chunk in progress written at least this often (<= 1 s)
    chunk_size: 1048576        # bytes, a chunk is also closed when it reaches this size
    queue_size: 200000         # messages buffered for the writer thread before dropping
    qos_depth: 1000            # KEEP_LAST depth of the recording subscriptions
    diagnostics_period: 1.0    # s
    ros_distro: jazzy
    poll_period: 0.02          # s, queued messages of every topic taken this often (log time = receipt time)
