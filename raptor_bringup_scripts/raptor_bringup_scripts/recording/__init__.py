"""MCAP recording and playback in rosbag2's layout.

Writer, recorder node, reader, replay node, QoS, message definitions, bag repair.
"""
