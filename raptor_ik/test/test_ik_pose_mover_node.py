"""pose_mover in a live graph (sim_plant, smc_controller, dls_ik).

Stow reaches its pose within 1 mrad within the velocity limits while dls_ik yields and ignores
twists; an abort holds the arm.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from raptor_description.config import load_config
from raptor_ik.pose_moves import load_poses

CFG = load_config()
POSES = load_poses(None, CFG)
NS = ['--ros-args', '-r', '__ns:=/raptor']
VELOCITY_SCALE = 0.5
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


class Graph:
    def __init__(self, ros) -> None:
        self.ros = ros
        self.states: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.setpoints: list[tuple[float, JointTrajectory]] = []
        self.pose_state: list[str] = []
        self.state_times: dict[str, float] = {}  # first time each state was seen
        self.dls_ik: dict[str, str] = {}
        node = ros.node
        node.create_subscription(JointState, '/raptor/joint_states', self._on_state, 100)
        node.create_subscription(
            JointTrajectory,
            '/raptor/joint_setpoint',
            lambda m: self.setpoints.append((time.monotonic(), m)),
            100,
        )
        node.create_subscription(String, '/raptor/pose_mover/state', self._on_pose_state, LATCHED)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.twist = node.create_publisher(TwistStamped, '/raptor/twist_cmd', 10)
        # watchdog 0.25 s as sim.sh: a stall of the shared cores does not brake the arm
        self.procs = [
            ros.start(['sim_plant', *NS, '-p', 'watchdog_timeout:=0.25']),
            ros.start(['smc_controller', *NS]),
            ros.start(['dls_ik', *NS]),
            ros.start(['pose_mover', *NS, '-p', f'velocity_scale:={VELOCITY_SCALE}']),
        ]
        ros.spin_until(
            lambda: self.pose_state and len(self.setpoints) > 50 and len(self.states) > 50,
            60,
            'the graph running',
        )

    def _on_pose_state(self, m: String) -> None:
        self.pose_state.append(m.data)
        self.state_times.setdefault(m.data, time.monotonic())

    def _on_state(self, m: JointState) -> None:
        names = list(m.name)
        order = [names.index(n) for n in CFG.joints.names]
        self.states.append(
            (time.monotonic(), np.array(m.position)[order], np.array(m.velocity)[order])
        )

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.endswith('dls_ik'):
                self.dls_ik = {kv.key: kv.value for kv in s.values}

    def call(self, service: str) -> Trigger.Response:
        cli = self.ros.node.create_client(Trigger, f'/raptor/pose_mover/{service}')
        self.ros.spin_until(cli.service_is_ready, 20, f'{service} service')
        fut = cli.call_async(Trigger.Request())
        self.ros.spin_until(fut.done, 10, f'{service} reply')
        return fut.result()

    def alive(self) -> None:
        for p in self.procs:
            assert p.poll() is None, self.ros.log(p)


def test_stow_reaches_the_pose_within_1_mrad_and_the_velocity_limits_and_an_abort_holds(ros):
    g = Graph(ros)
    limit = VELOCITY_SCALE * np.array(CFG.joints.velocity)
    reply = g.call('stow')
    assert reply.success, reply.message
    n_setpoints = len(g.setpoints)

    def twist_while(predicate, timeout, what):  # the pilot pushes the stick meanwhile: ignored
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, f'timed out waiting for {what}: {g.pose_state[-3:]}'
            msg = TwistStamped()
            msg.header.frame_id = 'raptor_base'
            msg.twist.linear.x = 0.1
            g.twist.publish(msg)
            ros.spin_for(0.05)

    ros.spin_until(lambda: 'moving to stow' in g.pose_state, 15, 'the move to start')
    started = time.monotonic()
    twist_while(lambda: time.monotonic() - started > 3.0, 10, 'the first 3 s of the move')
    ros.spin_until(
        lambda: g.pose_state[-1] == 'idle', 60, 'the move to end'
    )  # no twist after: teleop resumes
    ended = time.monotonic()
    moved = [(t, q, qd) for t, q, qd in g.states if g.state_times['moving to stow'] <= t <= ended]
    ros.spin_for(1.0)
    g.alive()
    q_end = g.states[-1][1]
    error = np.max(np.abs(q_end - POSES['stow']))
    fraction = np.abs([qd for _, _, qd in moved]) / np.array(CFG.joints.velocity)
    speed = np.max(fraction, axis=0)
    sent = np.array([m.points[0].velocities for _, m in g.setpoints[n_setpoints:]])
    print(
        f'stow: {error * 1e3:.3f} mrad from the pose; measured speed / joint limit '
        f'{np.round(speed, 3)}; {len(sent)} setpoints, dls_ik ignored '
        f'{g.dls_ik.get("twists_ignored_pose_mover")} twists'
    )
    assert error < 1e-3, (q_end, POSES['stow'])
    assert np.all(np.abs(sent) <= limit * (1 + 1e-9))  # the setpoints honour the limits
    # The arm follows them: within the joint limits (velocity_scale 0.5 of them, plus tracking
    # overshoot) in 99 % of the samples; a stall of this shared machine can leave a rare sample
    # faster.
    assert np.percentile(np.max(fraction, axis=1), 99) < 0.75, speed
    ros.spin_until(
        lambda: int(g.dls_ik.get('twists_ignored_pose_mover', 0)) > 10, 5, 'ignored twists counted'
    )
    assert int(g.dls_ik.get('pose_mover_resyncs', 0)) == 1
    # Abort half-way to deploy: the arm holds where it was, and dls_ik takes it back.
    assert g.call('deploy').success
    ros.spin_until(lambda: 'moving to deploy' in g.pose_state, 15, 'the move to deploy')
    ros.spin_for(3.0)
    reply = g.call('abort')
    assert reply.success and 'moving to deploy aborted' in reply.message, reply.message
    ros.spin_for(2.0)
    a = g.states[-1][1]
    ros.spin_for(1.0)
    b = g.states[-1][1]
    g.alive()
    assert g.pose_state[-1] == 'aborted: abort requested'
    assert np.max(np.abs(b - a)) < 1e-3, b - a  # held
    assert (
        np.max(np.abs(b - POSES['deploy'])) > 0.1 and np.max(np.abs(b - POSES['stow'])) > 0.1
    )  # on the way
