"""Standard-message conversions shared by the teleop nodes (message types only, no rclpy)."""

from __future__ import annotations

from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import Joy

from raptor_description.ros.vectors import six


def twist_stamped(twist: Sequence[float], stamp: Time, frame_id: str) -> TwistStamped:
    """TwistStamped from [linear xyz m/s, angular xyz rad/s]."""
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in twist[:3])
    msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(v) for v in twist[3:6])
    return msg


def twist_array(msg: TwistStamped) -> list[float]:
    """[linear xyz, angular xyz] of a TwistStamped."""
    return six(msg.twist.linear, msg.twist.angular)


def joy_message(axes: Sequence[float], buttons: Sequence[int], stamp: Time, frame_id: str) -> Joy:
    """sensor_msgs/Joy with the given normalized axes and 0/1 buttons."""
    msg = Joy()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.axes = [float(a) for a in axes]
    msg.buttons = [int(b) for b in buttons]
    return msg
