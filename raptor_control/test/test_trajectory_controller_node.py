"""trajectory_controller as its own process, with a probe arm that is wherever it is told.

One graph, in order: the example FollowJointTrajectory client succeeds along a spline; bad goals
and trajectories end with their error codes and never move the arm; the pilot's setpoints
preempt a running goal; a gripper goal reaches its opening; the owner is on `arm_owner`.
"""

from pathlib import Path
import subprocess
import sys
import time

from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory, GripperCommand
from control_msgs.msg import JointTolerance, JointTrajectoryControllerState
import numpy as np
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, UInt8
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_description.arm_owner import Owner

NS = '/raptor'
ARM = [f'raptor_joint{i}' for i in range(1, 7)]
Q0 = [0.0, 0.3, -0.5, 0.0, -0.6, 0.0]
EXAMPLE = Path(__file__).resolve().parents[2] / 'raptor_bringup_scripts' / 'examples'
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
Result = FollowJointTrajectory.Result


class ProbeArm:
    """joint_states at 100 Hz at the last joint_setpoint (the jaw follows gripper_cmd)."""

    def __init__(self, ros):
        n = ros.node
        self.q = np.array(Q0)
        self.jaw = 0.05
        self.rate = 0.0
        self.setpoints, self.owners, self.states = [], [], []
        self.pub = n.create_publisher(JointState, f'{NS}/joint_states', 10)
        n.create_subscription(JointTrajectory, f'{NS}/joint_setpoint', self._on_setpoint, 100)
        n.create_subscription(Float64, f'{NS}/gripper_cmd', self._on_jaw, 100)
        n.create_subscription(
            UInt8, f'{NS}/arm_owner', lambda m: self.owners.append(m.data), LATCHED
        )
        n.create_subscription(
            JointTrajectoryControllerState, f'{NS}/controller_state', self.states.append, 100
        )
        self.teleop = n.create_publisher(JointTrajectory, f'{NS}/teleop/joint_setpoint', 10)
        self.topic = n.create_publisher(JointTrajectory, f'{NS}/joint_trajectory', 10)
        n.create_timer(0.01, self._tick)

    def _on_setpoint(self, msg):
        self.q = np.array(msg.points[0].positions)
        self.setpoints.append(
            (time.monotonic(), self.q.copy(), np.array(msg.points[0].velocities))
        )

    def _on_jaw(self, msg):
        self.rate = msg.data

    def _tick(self):
        self.jaw = min(0.2, max(0.0, self.jaw + 0.1 * self.rate * 0.01))
        msg = JointState(name=ARM + ['raptor_jaw'], position=list(self.q) + [self.jaw])
        self.pub.publish(msg)


def point(q, t, v=None, **kw):
    return JointTrajectoryPoint(
        positions=list(q),
        velocities=[0.0] * len(q) if v is None else list(v),
        time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9))),
        **kw,
    )


def send(ros, client, traj, timeout=10.0):
    sent = client.send_goal_async(FollowJointTrajectory.Goal(trajectory=traj))
    ros.spin_until(sent.done, timeout, 'goal response')
    done = sent.result().get_result_async()
    ros.spin_until(done.done, timeout, 'goal result')
    return done.result().result


def test_trajectory_controller_graph(ros):
    ros.start(['trajectory_controller', '--ros-args', '-r', f'__ns:={NS}'])
    diags = ros.status_values('trajectory_controller')
    arm = ProbeArm(ros)
    client = ActionClient(ros.node, FollowJointTrajectory, f'{NS}/follow_joint_trajectory')
    ros.spin_until(lambda: client.server_is_ready() and arm.owners, 30, 'the action server')
    ros.spin_until(lambda: arm.setpoints, 10, 'the hold')
    assert arm.owners[-1] == Owner.NONE and np.allclose(arm.setpoints[-1][1], Q0)

    # The example client, as a user runs it: out and back on joint 1, SUCCESSFUL.
    example = subprocess.Popen(
        [
            sys.executable,
            str(EXAMPLE / 'follow_joint_trajectory_client.py'),
            '--ns',
            NS,
            '--delta',
            '0.2',
            '--duration',
            '1.0',
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    start = len(arm.setpoints)
    ros.spin_until(lambda: example.poll() is not None, 30, 'the example client')
    output = example.stdout.read()
    assert example.returncode == 0, output
    assert 'error_code 0' in output
    q1 = np.array([q[0] for _, q, _ in arm.setpoints[start:]])
    assert q1.max() == pytest_approx(0.2, 0.005) and abs(q1[-1]) < 1e-6
    # A spline sampled at the probe's joint states, not a step: each sample a fraction of the
    # move (a stalled probe on the loaded cores may skip a few samples).
    assert len(q1) > 100 and np.max(np.abs(np.diff(q1))) < 0.05
    assert Owner.TRAJECTORY in arm.owners and arm.owners[-1] == Owner.NONE
    assert arm.states, 'no controller_state'

    # Bad goals end with their codes and leave the arm where it is.
    held = arm.setpoints[-1][1].copy()
    bad = [
        (
            JointTrajectory(joint_names=ARM + ['elbow'], points=[point(Q0 + [0.0], 1.0)]),
            Result.INVALID_JOINTS,
        ),
        (
            JointTrajectory(joint_names=ARM, points=[point(Q0, 1.0, effort=[1.0] * 6)]),
            Result.INVALID_GOAL,
        ),
        (
            JointTrajectory(joint_names=ARM, points=[point(Q0, 1.0, v=[0.1] + [0.0] * 5)]),
            Result.INVALID_GOAL,
        ),
        (
            JointTrajectory(joint_names=ARM, points=[point([float('nan')] + Q0[1:], 1.0)]),
            Result.INVALID_GOAL,
        ),
        (
            JointTrajectory(
                joint_names=ARM, points=[point([0.0, -1.4, 0.0, 0.0, -0.6, 0.0], 3.0)]
            ),
            Result.INVALID_GOAL,
        ),  # the tool down through the skid plane
    ]
    past = JointTrajectory(joint_names=ARM, points=[point(Q0, 1.0)])
    past.header.stamp.sec = 1
    bad.append((past, Result.OLD_HEADER_TIMESTAMP))
    texts = []
    for traj, code in bad:
        result = send(ros, client, traj)
        assert result.error_code == code, result.error_string
        texts.append(result.error_string)
    assert 'keep-out' in texts[4] and ' - ' in texts[4], texts[4]
    ros.spin_for(0.3)
    assert np.allclose(arm.setpoints[-1][1], held)

    # The pilot preempts a running goal at once; the goal is aborted with the reason.
    far = list(held)
    far[0] += 0.3
    sent = client.send_goal_async(
        FollowJointTrajectory.Goal(
            trajectory=JointTrajectory(joint_names=ARM, points=[point(far, 3.0)])
        )
    )
    ros.spin_until(sent.done, 10, 'goal response')
    ros.spin_for(1.0)
    moving = arm.setpoints[-1][1].copy()
    assert moving[0] > held[0] + 0.02
    teleop = JointTrajectory(joint_names=ARM, points=[point(moving, 0.01)])
    for _ in range(20):
        arm.teleop.publish(teleop)
        ros.spin_for(0.01)
    done = sent.result().get_result_async()
    ros.spin_until(done.done, 5, 'the aborted result')
    assert done.result().result.error_code == Result.INVALID_GOAL
    assert 'preempted by the pilot' in done.result().result.error_string
    assert Owner.TELEOP in arm.owners
    # meanwhile an external goal is refused
    refused = send(ros, client, JointTrajectory(joint_names=ARM, points=[point(moving, 2.0)]))
    assert 'teleop has the arm' in refused.error_string
    ros.spin_until(lambda: arm.owners[-1] == Owner.NONE, 5, 'teleop idle')

    # The topic: a trajectory that ends in the past is a counted, logged rejection.
    before = len(arm.setpoints)
    arm.topic.publish(past)
    ros.spin_until(
        lambda: diags and int(diags[-1]['trajectories_rejected']) >= 1, 5, 'the counted rejection'
    )
    assert 'in the past' in diags[-1]['last_rejection']
    assert all(np.allclose(q, arm.setpoints[before - 1][1]) for _, q, _ in arm.setpoints[before:])

    # The jaw: a gripper goal reaches its opening through gripper_cmd.
    jaw = ActionClient(ros.node, GripperCommand, f'{NS}/gripper_cmd')
    ros.spin_until(jaw.server_is_ready, 10, 'the gripper action')
    goal = GripperCommand.Goal()
    goal.command.position = 0.1
    sent = jaw.send_goal_async(goal)
    ros.spin_until(sent.done, 10, 'gripper goal response')
    done = sent.result().get_result_async()
    ros.spin_until(done.done, 10, 'gripper result')
    assert done.result().result.reached_goal and abs(arm.jaw - 0.1) < 0.003
    goal.command.max_effort = 10.0
    sent = jaw.send_goal_async(goal)
    ros.spin_until(sent.done, 10, 'gripper goal response')
    done = sent.result().get_result_async()
    ros.spin_until(done.done, 10, 'gripper result')
    assert not done.result().result.reached_goal


def pytest_approx(value, tol):
    import pytest

    return pytest.approx(value, abs=tol)


def test_a_second_joint_trajectory_writer_stops_the_trajectory_and_names_both(ros):
    import rclpy

    ros.start(['trajectory_controller', '--ros-args', '-r', f'__ns:={NS}'])
    diags = ros.status_values('trajectory_controller')
    arm = ProbeArm(ros)
    ros.spin_until(lambda: arm.setpoints and arm.owners, 30, 'the hold')
    far = list(Q0)
    far[0] += 0.5
    arm.topic.publish(JointTrajectory(joint_names=ARM, points=[point(far, 4.0)]))
    ros.spin_until(lambda: arm.owners[-1] == Owner.TRAJECTORY, 5, 'the trajectory running')
    ros.spin_until(lambda: arm.setpoints[-1][1][0] > Q0[0] + 0.01, 5, 'the arm on its way')
    intruder = rclpy.create_node('intruder', context=ros.context)
    ros.executor.add_node(intruder)
    second = intruder.create_publisher(JointTrajectory, f'{NS}/joint_trajectory', 10)
    ros.spin_until(
        lambda: (
            second.publish(JointTrajectory(joint_names=ARM, points=[point(Q0, 1.0)]))
            or (diags and 'intruder' in diags[-1].get('writer_fault_joint_trajectory', ''))
        ),
        10,
        'the one-writer fault naming both',
    )
    assert diags[-1]['writer_fault_joint_trajectory'].startswith(
        f'2 writers on {NS}/joint_trajectory'
    )
    ros.spin_until(lambda: arm.owners[-1] == Owner.NONE, 5, 'the trajectory stopped')
    ros.executor.remove_node(intruder)
    intruder.destroy_node()
    ros.spin_for(1.5)  # the stop ramps down; then held
    held = arm.setpoints[-1][1].copy()
    assert 0.0 < held[0] - Q0[0] < 0.45  # stopped on the way
    arm.topic.publish(JointTrajectory(joint_names=ARM, points=[point(far, 1.0)]))
    ros.spin_for(1.0)
    assert np.allclose(arm.setpoints[-1][1], held)  # the topic is ignored from then on
    assert int(diags[-1]['trajectories_rejected']) >= 1


def test_oversized_trajectories_and_goals_are_refused_before_their_points_are_read(ros):
    """Issue 29, caps: a joint_trajectory over 4 MiB is refused unread (raw subscription).

    A goal over the point or name caps is refused in the goal callback (rclpy hands the goal
    over deserialized: the caps come before any point is read, not before the bytes are).
    Neither moves the arm.
    """
    ros.start(['trajectory_controller', '--ros-args', '-r', f'__ns:={NS}'])
    diags = ros.status_values('trajectory_controller')
    arm = ProbeArm(ros)
    client = ActionClient(ros.node, FollowJointTrajectory, f'{NS}/follow_joint_trajectory')
    ros.spin_until(lambda: client.server_is_ready() and arm.setpoints, 30, 'the action server')
    ros.spin_until(lambda: ros.node.count_subscribers(f'{NS}/joint_trajectory') > 0, 10, 'sub')
    far = list(Q0)
    far[0] += 0.5
    # 30 000 points of six positions, velocities and accelerations: about 4.6 MB
    big = JointTrajectory(
        joint_names=ARM,
        points=[JointTrajectoryPoint(positions=far, velocities=[0.0] * 6, accelerations=[0.0] * 6)]
        * 30_000,
    )
    arm.topic.publish(big)
    ros.spin_until(
        lambda: diags and int(diags[-1]['trajectories_rejected']) >= 1, 10, 'the refusal'
    )
    assert 'more than 4194304 (refused unread)' in diags[-1]['last_rejection']

    many = JointTrajectory(joint_names=ARM, points=[point(far, 1.0 + i) for i in range(10_001)])
    wide = FollowJointTrajectory.Goal(trajectory=JointTrajectory(joint_names=ARM))
    wide.path_tolerance = [JointTolerance(name=ARM[0])] * 257
    for goal, text in (
        (FollowJointTrajectory.Goal(trajectory=many), '10001 trajectory points, more than'),
        (wide, 'path_tolerance: 257 names, more than 256'),
    ):
        sent = client.send_goal_async(goal)
        ros.spin_until(sent.done, 10, 'goal response')
        assert not sent.result().accepted
        ros.spin_until(lambda: text in diags[-1]['last_rejection'], 5, text)
    assert int(diags[-1]['goals_rejected']) == 2
    ros.spin_for(0.3)
    assert np.allclose(arm.setpoints[-1][1], Q0)  # held where it was
