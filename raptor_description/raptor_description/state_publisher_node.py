"""Node `state_publisher`: what robot_state_publisher does, for this arm.

Sub `joint_states` (the six arm joints picked by name); pub `/tf` (tf2_msgs/TFMessage: raptor_base
-> raptor_link1 .. raptor_link6, and raptor_tool -> raptor_jaw_link when joint_states carries the
jaw, stamped with the joint_states stamp, at most `max_rate` per second) and, once at start,
`/tf_static` (transient local: raptor_link6 -> raptor_tool). A joint_states message without the six
joints or with non-finite positions is rejected, counted and logged (throttled); nothing is
published for it.
"""

from __future__ import annotations

from geometry_msgs.msg import Quaternion, Transform, TransformStamped, Vector3
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from raptor_description.config import load_config
from raptor_description.joint_order import joint_vector
from raptor_description.ros.node import (
    lean_publisher,
    lean_subscription,
    Params,
    ParamSpec,
    run_node,
)
from raptor_description.ros.stamps import to_ns
from raptor_description.tf_tree import FrameTransform, jaw_transform, link_transforms, RateGate

#: As tf2_ros's static broadcaster: every late joiner gets the fixed transforms.
TF_STATIC_QOS = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def transform_msg(f: FrameTransform, stamp) -> TransformStamped:
    """geometry_msgs/TransformStamped of one tree edge at `stamp` (builtin_interfaces/Time)."""
    msg = TransformStamped(
        child_frame_id=f.child,
        transform=Transform(
            translation=Vector3(x=f.translation[0], y=f.translation[1], z=f.translation[2]),
            rotation=Quaternion(
                x=f.rotation[0], y=f.rotation[1], z=f.rotation[2], w=f.rotation[3]
            ),
        ),
    )
    msg.header.stamp = stamp
    msg.header.frame_id = f.parent
    return msg


SPECS = [
    ParamSpec(
        'max_rate',
        50.0,
        'Most /tf messages per second (by joint_states stamps) [Hz]; '
        '0 = one per joint_states message.',
        min=0.0,
        max=1000.0,
        read_only=True,
    ),
]


class StatePublisher(Node):
    """joint_states -> /tf; the tool's fixed joint -> /tf_static."""

    def __init__(self) -> None:
        super().__init__('state_publisher')
        self.params = Params(self, SPECS)
        self._cfg = load_config()
        self._names = self._cfg.joints.names
        rate = self.params.max_rate
        self._gate = RateGate(1.0 / rate if rate > 0 else 0.0)
        self.rejected = 0
        self._tf = lean_publisher(self, TFMessage, '/tf', 10)
        self._static = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        tool = link_transforms(self._cfg, np.zeros(len(self._names)))[-1]
        self._static.publish(
            TFMessage(transforms=[transform_msg(tool, self.get_clock().now().to_msg())])
        )
        lean_subscription(self, JointState, 'joint_states', self._on_joint_states, 10)
        self.get_logger().info(
            f'/tf from {self.resolve_topic_name("joint_states")} '
            f'(at most {rate:g} Hz), {tool.parent} -> {tool.child} on /tf_static'
        )

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            q = joint_vector(self._names, msg.name, msg.position, 'position')
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().warn(
                f'joint_states rejected ({self.rejected} so far): {exc}', throttle_duration_sec=1.0
            )
            return
        stamp = msg.header.stamp
        t_ns = to_ns(stamp)
        if t_ns == 0:
            stamp = self.get_clock().now().to_msg()
            t_ns = to_ns(stamp)
        if self._gate.due(t_ns):  # the kinematics only for the messages that are published
            frames = link_transforms(self._cfg, q)[:-1]
            jaw = self._jaw(msg)
            if jaw is not None:
                frames.append(jaw)
            self._tf.publish(TFMessage(transforms=[transform_msg(f, stamp) for f in frames]))

    def _jaw(self, msg: JointState) -> FrameTransform | None:
        """Return the jaw's transform when the message carries a finite opening, else None."""
        if self._cfg.jaw.name not in msg.name:
            return None
        try:
            opening = joint_vector((self._cfg.jaw.name,), msg.name, msg.position, 'position')[0]
        except ValueError:
            return None
        return jaw_transform(self._cfg, float(opening))


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(StatePublisher, args)
