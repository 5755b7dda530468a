"""Twists in the camera's frame.

Rotated into raptor_base by the camera's pose, checked against FK, in the core and through the
dls_ik process (stick forward moves the tool away from the camera).
"""

import math

import numpy as np
import pytest
from test_ik_dls_node import Graph, Q_WORK
from tf2_msgs.msg import TFMessage

from raptor_description.dh import dh_fk
from raptor_description.ros.node import LATCHED_QOS
from raptor_description.tf_buffer import TransformBuffer
from raptor_dynamics.model import RaptorModel
from raptor_ik.rate_ik import RateIK, RateIKConfig
from raptor_ik.twist_frames import camera_problem, CameraFrame, FrameError, TwistFrames

MODEL = RaptorModel.default()
CAMERA = CameraFrame('camera', (0.45, -0.55, -0.2), (0.2, 0.5235987755982988, -0.4))


def frames_with_camera() -> TwistFrames:
    frames = TwistFrames(MODEL, TransformBuffer())
    frames.add_camera(CAMERA)
    return frames


def test_a_camera_twist_moves_the_tool_along_the_cameras_axes_by_fk():
    frames = frames_with_camera()
    for axis in range(3):
        v_camera = np.zeros(6)
        v_camera[axis] = 0.05
        v, frame = frames.resolve(v_camera, 'camera', 0, np.array(Q_WORK))
        assert frame == 'raptor_base'
        ik = RateIK(MODEL, RateIKConfig(), q0=np.array(Q_WORK))
        p0 = dh_fk(MODEL.cfg, ik.q)[:3, 3]
        for _ in range(100):  # 1 s
            q = ik.step(0.01, v, frame).q
        moved = dh_fk(MODEL.cfg, q)[:3, 3] - p0
        expected = 0.05 * CAMERA.rotation[:, axis]  # the camera's axis in raptor_base
        np.testing.assert_allclose(moved, expected, atol=2e-3)
    # forward (+x) is away from the camera: the tool's distance from it grows
    forward = CAMERA.rotation[:, 0]
    assert forward @ (dh_fk(MODEL.cfg, np.array(Q_WORK))[:3, 3] - np.array(CAMERA.xyz)) > 0.0


def test_camera_rotation_turns_the_angular_part_too_and_unknown_frames_are_refused():
    frames = frames_with_camera()
    q = np.array(Q_WORK)
    v, _ = frames.resolve(np.array([0, 0, 0, 0.1, 0, 0]), 'camera', 0, q)
    np.testing.assert_allclose(v[3:], 0.1 * CAMERA.rotation[:, 0])
    np.testing.assert_array_equal(v[:3], 0.0)
    assert frames.resolve(np.ones(6), 'raptor_tool', 0, q)[1] == 'raptor_tool'
    with pytest.raises(FrameError, match="'map' is not in the tree"):
        frames.resolve(np.ones(6), 'map', 0, q)
    assert 'must be a name other than' in camera_problem('raptor_tool', [0] * 6)
    assert 'finite' in camera_problem('cam', [0, 0, math.nan, 0, 0, 0])
    assert 'within' in camera_problem('cam', [50.0, 0, 0, 0, 0, 0])
    assert camera_problem('cam', [0.1, 0, 0, 0, 0.5, 0]) is None


def test_dls_ik_drives_the_tool_in_the_cameras_frame_and_refuses_unknown_frames(ros):
    pose = [*CAMERA.xyz, *CAMERA.rpy]
    static: list[TFMessage] = []
    g = Graph(
        ros,
        'rate:=100.0',
        'resync_threshold:=0.0',
        'follow_error:=0.0',
        f'camera_pose:={pose}',
        'camera_frame:=pilot_cam',
    )
    ros.node.create_subscription(TFMessage, '/tf_static', static.append, LATCHED_QOS)
    g.start_running()
    ros.spin_for(0.3)
    q0 = np.array(g.setpoints[-1].points[0].positions)
    g.stream_twist([0.05, 0, 0, 0, 0, 0], 1.0, frame='pilot_cam')
    g.stream_twist([0.05, 0, 0, 0, 0, 0], 0.5, frame='no_such_frame')  # refused: the tool stops
    ros.spin_for(0.5)
    q1 = np.array(g.setpoints[-1].points[0].positions)
    moved = dh_fk(MODEL.cfg, q1)[:3, 3] - dh_fk(MODEL.cfg, q0)[:3, 3]
    forward = CAMERA.rotation[:, 0]
    print(f'moved {np.round(moved, 4)} m, camera forward {np.round(forward, 4)}')
    assert (
        moved @ forward / np.linalg.norm(moved) > 0.999 and 0.03 < np.linalg.norm(moved) < 0.07
    ), moved
    ros.spin_until(
        lambda: int(g.last_counts().get('twists_rejected_frame', 0)) >= 20,
        5,
        'refused frames counted',
    )
    ros.spin_until(lambda: static, 5, 'the camera on /tf_static')
    t = static[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ('raptor_base', 'pilot_cam')
    assert [
        t.transform.translation.x,
        t.transform.translation.y,
        t.transform.translation.z,
    ] == list(CAMERA.xyz)
    assert g.proc.poll() is None, ros.log(g.proc)
