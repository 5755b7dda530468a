"""dls_ik's frames and the vehicle: the ROS side of `twist_input`, `twist_frames`, `stabiliser`.

`FrameInputs(node, model, params)` subscribes /tf and /tf_static into a `TransformBuffer`
(`raptor_description.ros.tf.TfListener`), latches dls_ik's camera on /tf_static and in the buffer,
checks each twist's stamp and frame (`accept`, `retry`), and with `stabilise` on turns every IK
step's twist into the one that holds the tool in the world (`shape`, from `vehicle_odometry`,
nav_msgs/Odometry). Counts and the stabilisation status go to dls_ik's /diagnostics.
"""

from __future__ import annotations

from typing import Any, Callable

from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from tf2_msgs.msg import TFMessage

from raptor_description.ros.node import lean_subscription, level_value, WARN
from raptor_description.ros.stamps import to_ns
from raptor_description.ros.tf import TF_STATIC_QOS, TfListener, transform_msg
from raptor_description.tf_buffer import Pose, TransformBuffer
from raptor_description.tf_tree import FrameTransform, quaternion
from raptor_description.urdf_gen import TOOL_FRAME
from raptor_dynamics.model import RaptorModel
from raptor_ik.kinematics import twist_to_base
from raptor_ik.stabiliser import Stabiliser
from raptor_ik.twist_frames import ARM_MOVING_FRAMES, CameraFrame, TwistFrames
from raptor_ik.twist_input import TwistInput
from raptor_ik.vehicle_input import VehicleInput


class FrameInputs:
    """The transform buffer, the twist checks and the stabiliser of one dls_ik node."""

    def __init__(self, node: Node, model: RaptorModel, params: Any) -> None:
        p = params
        self._node, self._params = node, params
        self.buffer = TransformBuffer()
        own = frozenset(p.frame_prefix + f for f in ARM_MOVING_FRAMES)  # from the model instead
        self.listener = TfListener(node, self.buffer, skip=own)
        self.frames = TwistFrames(model, self.buffer, p.frame_prefix)
        pose = [float(v) for v in p.camera_pose]
        self.camera = CameraFrame(p.camera_frame, tuple(pose[:3]), tuple(pose[3:]))
        self.frames.add_camera(self.camera)
        self._latch_camera()
        self.twists = TwistInput(self.frames, p.twist_max_age, p.twist_max_future, p.twist_timeout)
        self.vehicle = VehicleInput(
            self.buffer, self.frames.base, p.odometry_timeout, p.twist_max_age, p.twist_max_future
        )
        self.stabiliser = Stabiliser(p.stabilise_gain, p.stabilise_max_error)
        self.counts = {'stabilise_cycles': 0, 'stabilise_lost': 0, 'stabilise_unavailable': 0}
        self.status = ''  # why the tool is not held, while stabilise is on ('' = it is)
        self.error = 0.0  # the last stabilisation error [m]
        lean_subscription(node, Odometry, 'vehicle_odometry', self._on_odometry, 10)

    def configure(self) -> None:
        """Take the current parameter values (after a set)."""
        p = self._params
        self.twists.max_age, self.twists.max_future = p.twist_max_age, p.twist_max_future
        self.twists.max_wait = p.twist_timeout
        v = self.vehicle
        v.timeout, v.max_age, v.max_future = (
            p.odometry_timeout,
            p.twist_max_age,
            p.twist_max_future,
        )
        self.stabiliser.gain, self.stabiliser.max_error = p.stabilise_gain, p.stabilise_max_error
        if not p.stabilise:
            self.stabiliser.reset()
            self.status = ''

    def _latch_camera(self) -> None:
        """Latch raptor_base -> camera on /tf_static, so that viewers show where it looks from."""
        c = self.camera
        f = FrameTransform(self.frames.base, c.name, c.xyz, quaternion(c.rotation))
        pub = self._node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        pub.publish(
            TFMessage(transforms=[transform_msg(f, self._node.get_clock().now().to_msg())])
        )
        self._camera_pub = pub

    def accept(self, twist: np.ndarray, frame: str, stamp, now_ns: int, q: np.ndarray):
        """(twist, IK frame) of a received twist, None while it waits; TwistRefused if refused."""
        return self.twists.offer(twist, frame, to_ns(stamp), now_ns, q)

    def _on_odometry(self, msg: Odometry) -> None:
        pp, o = msg.pose.pose.position, msg.pose.pose.orientation
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        reason = self.vehicle.offer(
            to_ns(msg.header.stamp),
            msg.header.frame_id,
            msg.child_frame_id,
            (pp.x, pp.y, pp.z),
            (o.x, o.y, o.z, o.w),
            (lin.x, lin.y, lin.z),
            (ang.x, ang.y, ang.z),
            self._node.get_clock().now().nanoseconds,
        )
        if reason:
            self._node.get_logger().warn(
                f'vehicle_odometry rejected: {reason}', throttle_duration_sec=1.0
            )

    def shape(self, ik) -> Callable | None:
        """Return the IKLoop step hook while stabilise is on (None when off)."""
        if not self._params.stabilise:
            return None

        def hold_in_world(twist, frame, dt):
            now = self._node.get_clock().now().nanoseconds
            state, why = self.vehicle.state(now)
            if state is None:
                self.stabiliser.reset()
                self.counts['stabilise_unavailable'] += 1
                self.status = f'not stabilising: {why}'
                return twist, frame
            p_d, r_d = ik.desired_pose
            pilot = twist
            if twist is not None and frame == TOOL_FRAME:
                pilot = twist_to_base(twist, r_d)
            step = self.stabiliser.step(state, Pose(r_d, p_d), pilot, dt)
            self.counts['stabilise_cycles'] += 1
            self.error = step.position_error
            if step.lost:
                self.counts['stabilise_lost'] += 1
                self.status = (
                    f'cannot hold the tool: {step.position_error:.3f} m, '
                    f'{step.angle_error:.3f} rad from its world pose (limits)'
                )
                self._node.get_logger().warn(self.status, throttle_duration_sec=1.0)
            else:
                self.status = ''
            return self._bounded(step.twist), 'raptor_base'

        return hold_in_world

    def _bounded(self, twist: np.ndarray) -> np.ndarray:
        """Return the twist scaled down to max_linear_speed and max_angular_speed."""
        p = self._params
        lin, ang = np.linalg.norm(twist[:3]), np.linalg.norm(twist[3:])
        k = min(1.0, p.max_linear_speed / max(lin, 1e-12), p.max_angular_speed / max(ang, 1e-12))
        return twist * k

    def reset(self) -> None:
        """Drop the waiting twist and the stabiliser's target (a resync, a hand-over)."""
        self.twists.drop()
        self.stabiliser.reset()

    def status_over(self, level, message: str) -> tuple:
        """(level, message) of dls_ik's status, WARN with the reason while the tool is not held."""
        if self._params.stabilise and self.status and level_value(level) < level_value(WARN):
            return WARN, f'stabilise: {self.status}'
        return level, message

    def values(self) -> dict:
        """Counters and state for /diagnostics."""
        out = {**self.listener.counts, **self.vehicle.counts, **self.counts}
        if self._params.stabilise:
            out['stabilising'] = self.status or 'yes'
            out['stabilise_error'] = f'{self.error:.4f}'
        return out
