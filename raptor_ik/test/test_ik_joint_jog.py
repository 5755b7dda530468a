"""Joint jog: jog commands are checked, RateIK.step_joints moves only the jogged joint.

RateIK.step_joints keeps within the limits, and dls_ik as a process turns joint_jog into
setpoints that move only that joint.
"""

from control_msgs.msg import JointJog
import numpy as np
import pytest
from test_ik_dls_node import Graph, NAMES, Q_WORK

from raptor_dynamics.model import RaptorModel
from raptor_ik.joint_jog import jog_rates
from raptor_ik.rate_ik import RateIK, RateIKConfig

MODEL = RaptorModel.default()
LIMIT = MODEL.velocity_limit


def test_jog_commands_are_checked():
    np.testing.assert_array_equal(
        jog_rates(NAMES, ['raptor_joint3'], [0.4], LIMIT), [0, 0, 0.4, 0, 0, 0]
    )
    np.testing.assert_array_equal(
        jog_rates(NAMES, ['raptor_joint6', 'raptor_joint1'], [-0.1, 0.2], LIMIT),
        [0.2, 0, 0, 0, 0, -0.1],
    )
    for names, v, match in (
        (['raptor_joint3'], [0.4, 0.1], '1 names but 2 velocities'),
        ([], [], '0 names'),
        (['raptor_jaw'], [0.1], 'unknown joints'),
        (['raptor_joint2', 'raptor_joint2'], [0.1, 0.1], 'named twice'),
        (['raptor_joint2'], [float('nan')], 'NaN or Inf'),
        (['raptor_joint2'], [5.0], 'beyond its velocity limit 1.0'),
    ):
        with pytest.raises(ValueError, match=match):
            jog_rates(NAMES, names, v, LIMIT)


def test_step_joints_moves_only_the_jogged_joint_within_its_limits():
    ik = RateIK(
        MODEL, RateIKConfig(velocity_scale=0.5, acceleration_limit=2.0), q0=np.array(Q_WORK)
    )
    rates = jog_rates(NAMES, ['raptor_joint3'], [1.2], LIMIT)
    q = [ik.q]
    for _ in range(300):  # 3 s at 100 Hz
        step = ik.step_joints(0.01, rates)
        q.append(step.q)
        assert abs(step.qd[2]) <= 0.5 * LIMIT[2] + 1e-12  # velocity_scale holds
    q = np.array(q)
    moved = np.abs(q[-1] - q[0])
    assert moved[2] > 1.0 and np.all(moved[[0, 1, 3, 4, 5]] == 0.0), moved
    qd = np.diff(q[:, 2]) / 0.01
    assert np.max(np.abs(np.diff(qd))) / 0.01 <= 2.0 + 1e-6  # the acceleration limit holds
    for _ in range(2000):  # keep jogging: stops at the joint's position limit
        step = ik.step_joints(0.01, rates)
    assert step.q[2] <= MODEL.upper[2] and step.result.clamped
    back = ik.step(
        0.01, np.zeros(6)
    )  # a twist after the jog starts from the jogged pose (no pull back)
    assert np.max(np.abs(back.q - step.q)) < 1e-3


def test_dls_ik_turns_a_joint_jog_into_setpoints_of_that_joint_only(ros):
    g = Graph(ros, 'rate:=100.0', 'resync_threshold:=0.0', 'follow_error:=0.0')
    jog = ros.node.create_publisher(JointJog, '/raptor/joint_jog', 10)
    ros.spin_until(
        lambda: ros.node.count_subscribers('/raptor/joint_jog') > 0,
        10,
        'dls_ik subscribing joint_jog',
    )
    g.start_running()
    ros.spin_for(0.3)
    before = np.array(g.setpoints[-1].points[0].positions)
    for _ in range(50):  # 1 s of joint 4 at 0.5 rad/s, joint_states held (the probe is the "arm")
        jog.publish(JointJog(joint_names=['raptor_joint4'], velocities=[0.5]))
        g.publish_joints(Q_WORK)
        ros.spin_for(0.02)
    jog.publish(JointJog(joint_names=['raptor_joint4', 'raptor_jaw'], velocities=[0.5, 0.1]))
    jog.publish(JointJog(joint_names=['raptor_joint4'], displacements=[0.1], velocities=[0.5]))
    ros.spin_for(0.5)
    after = np.array(g.setpoints[-1].points[0].positions)
    moved = np.abs(after - before)
    assert 0.3 < moved[3] < 0.6 and np.all(moved[[0, 1, 2, 4, 5]] < 1e-9), moved
    ros.spin_until(
        lambda: (
            g.last_counts().get('jogs_rejected') == '2'
            and int(g.last_counts().get('jogs', 0)) >= 40
        ),
        5,
        'jog counts on /diagnostics',
    )
    assert g.proc.poll() is None, ros.log(g.proc)
