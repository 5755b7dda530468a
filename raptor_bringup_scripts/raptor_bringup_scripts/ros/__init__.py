"""The ROS side that raptor_bringup_scripts' nodes share (rclpy here; the nodes are `*_node.py`).

- `topic_tap`: `TopicTap`, raw subscriptions taken by polling (mcap_record, live_view);
- `parameter_bridge`: `ParameterBridge`, live_view's mixin for the nodes' parameter services.
"""
