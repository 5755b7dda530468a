"""The ROS side of raptor_ik's nodes beyond the node modules (rclpy here).

- `dls_ik_frames`: `FrameInputs`, dls_ik's /tf listener, camera latch, odometry and stabiliser;
- `clearance_publisher`: `ClearancePublisher`, dls_ik's keep-out clearance on its topic.
"""
