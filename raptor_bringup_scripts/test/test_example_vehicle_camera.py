"""The vehicle-frame example drives the tool along its camera's view through the live tree.

state_publisher (the mount base_link -> raptor_base), dls_ik, the probe as the arm (joint_states
at 100 Hz) and `examples/vehicle_camera_teleop.py` (base_link -> pilot_camera on /tf_static,
twists in pilot_camera): the tool moves along the camera's x axis as seen from raptor_base.
"""

from pathlib import Path
import sys

import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from raptor_description.mount import rpy_matrix
from raptor_dynamics.model import RaptorModel

EXAMPLE = Path(__file__).resolve().parents[1] / 'examples' / 'vehicle_camera_teleop.py'
MODEL = RaptorModel.default()
Q = [0.3, 0.5, -1.0, 0.4, -0.8, 0.2]
CAMERA_RPY = (0.0, 0.4, -0.3)  # the example's default camera_pose angles


def test_the_example_drives_the_tool_along_its_cameras_view(ros):
    ns = ['--ros-args', '-r', '__ns:=/raptor']
    ros.start(['state_publisher', *ns])
    dls = ros.start(
        [
            'dls_ik',
            *ns,
            '-p',
            'state_timeout:=0.5',
            '-p',
            'resync_threshold:=0.0',
            '-p',
            'follow_error:=0.0',
        ]
    )
    setpoints: list[JointTrajectory] = []  # dls_ik's, sent while twists command the arm
    ros.node.create_subscription(
        JointTrajectory, '/raptor/teleop/joint_setpoint', setpoints.append, 100
    )
    diags = ros.status_values('dls_ik')
    js = ros.node.create_publisher(JointState, '/raptor/joint_states', 10)
    ros.node.create_timer(0.01, lambda: js.publish(JointState(name=MODEL.joint_names, position=Q)))
    ros.spin_until(
        lambda: diags and int(diags[-1].get('idle_cycles', 0)) > 0, 30, 'dls_ik running, idle'
    )
    example = ros.start([sys.executable, str(EXAMPLE), *ns], name='vehicle_camera_teleop')
    ros.spin_until(lambda: example.poll() is not None, 40, 'the example to finish')
    assert example.returncode == 0 and 'done' in ros.log(example), ros.log(example)
    ros.spin_for(0.5)
    moved = MODEL.fk(setpoints[-1].points[0].positions)[:3, 3] - MODEL.fk(Q)[:3, 3]
    view = rpy_matrix(CAMERA_RPY)[:, 0]  # the mount is level: raptor_base axes = base_link's
    print(f'moved {np.round(moved, 4)} m; the camera looks along {np.round(view, 3)}')
    assert moved @ view / np.linalg.norm(moved) > 0.995, moved
    assert 0.07 < np.linalg.norm(moved) < 0.12, moved  # 0.05 m/s for 2 s (+ twist_timeout)
    assert dls.poll() is None, ros.log(dls)
