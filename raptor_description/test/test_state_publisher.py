"""state_publisher as its own process.

joint_states -> /tf (the FK), the tool -> latched /tf_static, bad joint_states rejected and counted
without stopping the node.
"""

import numpy as np
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from raptor_description.config import load_config
from raptor_description.dh import dh_fk
from raptor_description.state_publisher_node import TF_STATIC_QOS
from raptor_description.tf_tree import compose, FrameTransform

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]


def _frames(msg: TFMessage) -> list[FrameTransform]:
    return [
        FrameTransform(
            t.header.frame_id,
            t.child_frame_id,
            (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z),
            (
                t.transform.rotation.x,
                t.transform.rotation.y,
                t.transform.rotation.z,
                t.transform.rotation.w,
            ),
        )
        for t in msg.transforms
    ]


def test_joint_states_become_tf_and_the_tool_is_latched(ros):
    proc = ros.start(
        ['state_publisher', '--ros-args', '-r', '__ns:=/raptor', '-p', 'max_rate:=0.0']
    )
    tfs: list[TFMessage] = []
    ros.node.create_subscription(TFMessage, '/tf', tfs.append, 100)
    js = ros.node.create_publisher(JointState, '/raptor/joint_states', 10)
    ros.spin_until(
        lambda: (
            js.get_subscription_count() > 0
            and ros.node.count_publishers('/tf') > 0
            or proc.poll() is not None
        ),
        30,
        'state_publisher up',
    )
    assert proc.poll() is None, ros.log(proc)

    q = np.array([0.3, -0.5, 0.9, 0.2, -1.1, 0.4])
    good = JointState(name=NAMES[::-1] + ['raptor_jaw'], position=[*q[::-1].tolist(), 0.05])
    good.header.stamp.sec, good.header.stamp.nanosec = 1234, 5678
    missing = JointState(name=NAMES[:5], position=q[:5].tolist())
    nan = JointState(name=NAMES, position=[0.0, float('nan'), 0.0, 0.0, 0.0, 0.0])
    for msg in (missing, nan, good):
        js.publish(msg)
        ros.spin_for(0.2)
    ros.spin_until(lambda: tfs, 10, '/tf')
    assert len(tfs) == 1, 'a rejected joint_states message was turned into /tf'
    frames = _frames(tfs[0])
    assert [f.child for f in frames] == [f'raptor_link{i}' for i in range(1, 7)] + [
        'raptor_jaw_link'
    ]
    assert all(
        (t.header.stamp.sec, t.header.stamp.nanosec) == (1234, 5678) for t in tfs[0].transforms
    )
    jaw = frames.pop()  # the jaw slides along the tool x axis by its opening
    assert (jaw.parent, jaw.translation, jaw.rotation) == (
        'raptor_tool',
        (0.05, 0.0, 0.0),
        (0.0, 0.0, 0.0, 1.0),
    )

    static: list[TFMessage] = []
    ros.node.create_subscription(
        TFMessage, '/tf_static', static.append, TF_STATIC_QOS
    )  # a late joiner
    ros.spin_until(lambda: static, 10, 'latched /tf_static')
    np.testing.assert_allclose(
        compose(frames + _frames(static[0])), dh_fk(load_config(), q), atol=1e-9
    )
    log = ros.log(proc)
    assert 'joint_states rejected (1 so far)' in log and 'joints missing' in log, log
    assert ros.stop(proc) == 0, ros.log(proc)
