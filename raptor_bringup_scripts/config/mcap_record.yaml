# Defaults of mcap_record (also usable as --ros-args --params-file).
# `topics` / `exclude_topics` (string lists) are unset by default = record every topic;
# set e.g.  topics: [joint_states, joint_setpoint]  (relative names resolve in the node namespace).
/**:
  ros__parameters:
    output: ''  # MCAP file to write (a bag directory with max_file_duration); empty: raptor_<UTC time>.mcap (raptor_<UTC time>/) in the working directory.
    max_file_duration: 0.0  # Split into files of this many seconds of log time each, in a rosbag2 bag directory with metadata.yaml [s]; 0: one file.
    discovery_period: 0.5  # Graph scan period for new topics [s].
    flush_period: 0.5  # The chunk in progress is written at this period [s] (<= 1).
    chunk_size: 1048576  # Uncompressed size at which a chunk is closed early [bytes].
    queue_size: 200000  # Messages buffered for the writer thread before dropping.
    qos_depth: 1000  # KEEP_LAST depth of the recording subscriptions.
    diagnostics_period: 1.0  # Period of the /diagnostics report [s].
    ros_distro: jazzy  # ros_distro written into the rosbag2 metadata.
    poll_period: 0.02  # Every topic's queued messages are taken at this period [s] (log times are receipt times, independent of it); at most qos_depth per topic wait.
