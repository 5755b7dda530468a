"""dls_ik as its own process.

Twists in, setpoints out at the configured rate, stale stop, rejections, stamps, a stalled
joint_states stream.
"""

from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory

from raptor_description.ros.tf import TF_STATIC_QOS, transform_msg
from raptor_description.tf_tree import FrameTransform
from raptor_dynamics.model import RaptorModel

YAML = Path(__file__).resolve().parents[1] / 'config' / 'dls_ik.yaml'
MODEL = RaptorModel.default()
NAMES = list(MODEL.joint_names)
Q_WORK = [0.3, 0.5, -1.0, 0.4, -0.8, 0.2]


class Graph:
    """dls_ik plus probe publishers/subscribers in the test's ROS graph.

    Once `publish_joints(q)` has been called the probe is the arm: it publishes q as
    joint_states at 100 Hz while it spins (dls_ik holds when they stop: `state_timeout`, 0.5 s
    here unless a test sets it).
    """

    def __init__(self, ros, *params: str) -> None:
        self.ros = ros
        args = ['dls_ik', '--ros-args', '-r', '__ns:=/raptor', '--params-file', str(YAML)]
        for p in ('state_timeout:=0.5', *params):
            args += ['-p', p]
        self.proc = ros.start(args)
        node = ros.node
        self.setpoints: list[JointTrajectory] = []
        self._sent: dict[int, float] = {}  # id(setpoint) -> its publisher's source timestamp [s]
        self.diags: list = []
        self.twists_sent = 0
        node.create_subscription(
            JointTrajectory, '/raptor/teleop/joint_setpoint', self._on_setpoint, 100
        )
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.js = node.create_publisher(JointState, '/raptor/joint_states', 10)
        self.q_arm = None  # what the probe streams as joint_states (None: nothing)
        node.create_timer(0.01, lambda: self.q_arm is not None and self._send_joints())
        self.tw = node.create_publisher(TwistStamped, '/raptor/twist_cmd', 10)
        ros.spin_until(
            lambda: (
                node.count_subscribers('/raptor/joint_states') > 0
                and node.count_subscribers('/raptor/twist_cmd') > 0
                and node.count_publishers('/raptor/teleop/joint_setpoint') > 0
            ),
            30,
            'dls_ik up',
        )

    def _on_setpoint(self, msg: JointTrajectory, info) -> None:
        self._sent[id(msg)] = info['source_timestamp'] * 1e-9
        self.setpoints.append(msg)

    def sent(self, msg: JointTrajectory) -> float:
        """When dls_ik published `msg` (the middleware's source timestamp, system clock) [s]."""
        return self._sent[id(msg)]

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.endswith('dls_ik'):
                self.diags.append((s.message, {v.key: v.value for v in s.values}))

    def publish_joints(self, q) -> None:
        self.q_arm = list(map(float, q))
        self._send_joints()

    def _send_joints(self) -> None:
        msg = JointState(name=NAMES, position=self.q_arm)
        msg.header.stamp = self.ros.node.get_clock().now().to_msg()
        self.js.publish(msg)

    def publish_twist(self, v, frame='raptor_base', stamp_offset=0.0) -> None:
        msg = TwistStamped()
        now = self.ros.node.get_clock().now().nanoseconds + round(stamp_offset * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        msg.header.frame_id = frame
        (
            msg.twist.linear.x,
            msg.twist.linear.y,
            msg.twist.linear.z,
            msg.twist.angular.x,
            msg.twist.angular.y,
            msg.twist.angular.z,
        ) = map(float, v)
        self.tw.publish(msg)
        self.twists_sent += 1

    def stream_twist(self, v, seconds, frame='raptor_base', hz=50.0, stamp_offset=0.0) -> float:
        """Publish v at hz for `seconds` worth of messages; the wall time it took [s]."""
        t0 = time.monotonic()
        for _ in range(int(seconds * hz)):
            self.publish_twist(v, frame, stamp_offset)
            self.ros.spin_for(1.0 / hz)
        return time.monotonic() - t0

    def start_running(self, q=Q_WORK) -> None:
        """Joint states, then a zero twist (the pilot's deadman) until the first setpoint."""
        self.publish_joints(q)
        self.ros.spin_for(0.2)
        end = time.monotonic() + 10
        while not self.setpoints and time.monotonic() < end:
            self.publish_twist([0.0] * 6)
            self.ros.spin_for(0.02)
        assert self.setpoints, 'no first setpoint'

    def last_counts(self) -> dict:
        return self.diags[-1][1] if self.diags else {}


def test_setpoints_only_while_the_pilot_commands_then_at_the_configured_rate(ros):
    g = Graph(ros, 'rate:=100.0', 'resync_threshold:=0.0', 'follow_error:=0.0')
    ros.spin_until(lambda: g.diags, 10, 'diagnostics')
    assert g.diags[-1][0] == 'waiting for joint_states' and not g.setpoints
    # The probe's twist publisher is matched (the scripts wait for this before the joystick).
    ros.spin_until(lambda: g.diags[-1][1].get('twist_publishers') == '1', 10, 'twist_publishers 1')
    g.publish_joints(Q_WORK)
    ros.spin_for(0.5)
    assert not g.setpoints  # idle: dls_ik does not own the arm, it sends nothing
    ros.spin_until(lambda: g.diags[-1][0].startswith('idle'), 5, 'idle status')
    g.stream_twist([0.0] * 6, 1.5)
    msgs = list(g.setpoints)
    assert len(msgs) > 50
    periods = np.diff([g.sent(m) for m in msgs])
    assert abs(np.median(periods) - 0.01) < 0.001, np.median(periods)
    m = msgs[-1]
    assert list(m.joint_names) == NAMES and len(m.points) == 1
    np.testing.assert_allclose(m.points[0].positions, Q_WORK, atol=1e-12)  # holds the measured q
    assert len(m.points[0].velocities) == 6 and len(m.points[0].accelerations) == 6
    # The form a joint_trajectory_controller accepts: start on receipt, reached one period later.
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (0, 0)
    assert (m.points[0].time_from_start.sec, m.points[0].time_from_start.nanosec) == (
        0,
        10_000_000,
    )
    ros.spin_for(0.4)
    count = len(g.setpoints)
    ros.spin_for(0.3)
    assert len(g.setpoints) == count  # the twist went stale: no more setpoints


def test_twists_move_the_arm_and_a_stale_twist_stops_it_within_0_2_s(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    g.start_running()
    p0 = MODEL.fk(Q_WORK)[:3, 3]
    streamed = g.stream_twist([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0)
    t_last = ros.node.get_clock().now().nanoseconds * 1e-9
    moving = g.setpoints[-1].points[0]
    assert np.abs(moving.velocities).max() > 0.01
    ros.spin_for(0.6)
    # stale: ramped down to rest within 0.2 s, and then nothing more is sent
    assert not [m for m in g.setpoints if g.sent(m) > t_last + 0.2]
    last = g.setpoints[-1].points[0]
    assert not np.any(last.velocities)
    dx = MODEL.fk(last.positions)[:3, 3] - p0
    # At most the streamed time (a loaded probe streams longer than 1 s) plus the 0.1 s
    # twist_timeout.
    assert (
        -0.05 * (streamed + 0.1) - 1e-3 < dx[0] < -0.035
        and abs(dx[1]) < 2e-3
        and abs(dx[2]) < 2e-3
    )
    periods = np.diff([g.sent(m) for m in g.setpoints])
    assert abs(np.median(periods) - 0.01) < 0.001  # the default 100 Hz
    assert int(g.last_counts()['twists']) >= 40


def test_tool_frame_and_default_frame(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0', 'default_frame:=raptor_tool')
    g.start_running()
    T0 = MODEL.fk(Q_WORK)
    streamed = g.stream_twist(
        [0.0, 0.0, 0.04, 0.0, 0.0, 0.0], 1.0, frame=''
    )  # empty frame -> raptor_tool
    ros.spin_for(0.5)
    d = MODEL.fk(g.setpoints[-1].points[0].positions)[:3, 3] - T0[:3, 3]
    along = d @ T0[:3, 2]
    # At most the streamed time (a loaded probe streams longer than 1 s) plus the 0.1 s
    # twist_timeout.
    assert (
        0.025 < along < 0.04 * (streamed + 0.1) + 1e-3
        and np.linalg.norm(d - along * T0[:3, 2]) < 3e-3
    )


def test_nan_unknown_frame_and_absurd_twists_are_rejected_and_counted(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    g.start_running()
    accepted = g.twists_sent  # the zero twists that started it
    g.stream_twist([np.nan, 0.0, 0.0, 0.0, 0.0, 0.0], 0.4)
    g.stream_twist([0.05, 0.0, 0.0, 0.0, 0.0, np.inf], 0.2)
    g.stream_twist([0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.4, frame='world')
    g.stream_twist([0.0, 0.0, 0.0, 1e300, 0.0, 0.0], 0.2)
    g.stream_twist([2.5, 0.0, 0.0, 0.0, 0.0, 0.0], 0.2)
    ros.spin_for(0.3)
    c = g.last_counts()
    assert int(c['twists_rejected_nonfinite']) >= 20 and int(c['twists_rejected_frame']) >= 10
    assert int(c['twists_rejected_speed']) >= 10
    assert int(c['twists']) == accepted  # none of the bad ones
    for m in g.setpoints:
        assert np.all(np.isfinite(m.points[0].positions))
        np.testing.assert_allclose(m.points[0].positions, Q_WORK, atol=1e-12)
    assert 'rejected' in ros.log(g.proc)


def test_resync_service_and_automatic_resync(ros):
    g = Graph(ros)  # default resync_threshold 0.2 rad
    g.start_running()
    g.stream_twist([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.4)
    ros.spin_for(0.3)  # stale: stopped and holding
    moved = np.array(g.setpoints[-1].points[0].positions)
    assert np.abs(moved - Q_WORK).max() > 1e-3
    cli = ros.node.create_client(Trigger, '/raptor/dls_ik/resync')
    ros.spin_until(cli.service_is_ready, 10, 'resync service')
    fut = cli.call_async(Trigger.Request())
    ros.spin_until(fut.done, 10, 'resync reply')
    assert fut.result().success
    g.stream_twist([0.0] * 6, 0.2)
    np.testing.assert_allclose(g.setpoints[-1].points[0].positions, Q_WORK, atol=1e-12)
    far = np.array(Q_WORK) + [0.5, 0, 0, 0, 0, 0]  # measured jumps 0.5 rad: automatic resync
    g.publish_joints(far)
    g.stream_twist([0.0] * 6, 0.3)
    np.testing.assert_allclose(g.setpoints[-1].points[0].positions, far, atol=1e-12)
    # /diagnostics come twice a second: wait for the report that holds the counts.
    ros.spin_until(
        lambda: int(g.last_counts().get('resyncs_automatic', 0)) >= 1, 3, 'automatic resync count'
    )
    assert g.last_counts()['resyncs_requested'] == '1'
    bad = JointState(name=NAMES[:5], position=[0.0] * 5)
    g.js.publish(bad)
    ros.spin_until(
        lambda: int(g.last_counts().get('joint_states_rejected', 0)) >= 1, 3, 'rejection count'
    )


def set_param(ros, name, value):
    cli = ros.node.create_client(SetParameters, '/raptor/dls_ik/set_parameters')
    ros.spin_until(cli.service_is_ready, 10, 'set_parameters service')
    pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    ros.spin_until(fut.done, 10, 'set_parameters reply')
    return fut.result().results[0]


def test_parameters_are_validated_on_set(ros):
    Graph(ros)
    r = set_param(ros, 'singularity_hard_stop', 10.0)
    assert not r.successful and 'singularity_hard_stop' in r.reason
    r = set_param(ros, 'position_gain', 500.0)
    assert not r.successful and 'rate' in r.reason
    r = set_param(ros, 'damping', -1.0)
    assert not r.successful
    assert set_param(ros, 'damping', 0.05).successful
    r = set_param(ros, 'state_timeout', 0.01)  # one period at 100 Hz
    assert not r.successful and '2 periods' in r.reason
    r = set_param(ros, 'stabilise_gain', 60.0)
    assert not r.successful and 'rate / 2' in r.reason
    r = set_param(ros, 'twist_max_age', 2.0)  # a safety bound: at most 0.5 s
    assert not r.successful and 'out of range' in r.reason
    # Attack 5: 10 s was accepted (268 mm of travel after a dead joystick); at most 0.5 s.
    assert not set_param(ros, 'twist_timeout', 10.0).successful
    assert set_param(ros, 'twist_timeout', 0.5).successful


def test_stale_and_future_twist_stamps_are_refused_and_stamp_zero_is_now(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    g.start_running()
    g.stream_twist([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.4, stamp_offset=-2.0)  # 2 s old
    g.stream_twist([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.4, stamp_offset=+1.0)  # 1 s ahead
    ros.spin_for(0.3)
    held = [m.points[0].positions for m in g.setpoints]
    np.testing.assert_allclose(held[-1], Q_WORK, atol=1e-12)  # neither moved the arm
    c = g.last_counts()
    assert int(c['twists_rejected_stale']) >= 15 and int(c['twists_rejected_future']) >= 15
    assert 'stamp 2.0' in ros.log(g.proc) and 'in the future' in ros.log(g.proc)
    msg = TwistStamped()  # stamp 0: now
    msg.header.frame_id = 'raptor_base'
    msg.twist.linear.x = -0.05
    for _ in range(25):
        g.tw.publish(msg)
        ros.spin_for(0.02)
    ros.spin_for(0.2)
    assert MODEL.fk(g.setpoints[-1].points[0].positions)[0, 3] < MODEL.fk(Q_WORK)[0, 3] - 0.01


def test_a_joint_states_stall_holds_the_setpoint_and_the_first_fresh_state_resyncs(ros):
    """Issue 29 item 4, through the node: joint_states stop for 1 s while the stick is held.

    The probe is an ideal arm (it reports the latest setpoint) until it stalls; main's dls_ik
    kept integrating the twist meanwhile (the tool's setpoint ran 0.1 m ahead of the arm).
    """
    g = Graph(ros, 'resync_threshold:=0.2', 'state_timeout:=0.05')
    g.start_running()
    v = [-0.1, 0.0, 0.0, 0.0, 0.0, 0.0]

    def drive(seconds: float, stalled: bool, echo: bool = True) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            g.publish_twist(v)
            if stalled or echo:
                g.q_arm = None if stalled else list(g.setpoints[-1].points[0].positions)
            ros.spin_for(0.02)

    drive(1.0, stalled=False)
    arm = g.setpoints[-1].points[0].positions  # where the arm stopped
    clock = ros.node.get_clock()  # the system clock, as the setpoints' source timestamps
    t_stall = clock.now().nanoseconds * 1e-9
    drive(1.0, stalled=True)
    t_resume = clock.now().nanoseconds * 1e-9
    g.q_arm = list(arm)  # the plant comes back where it stopped
    drive(0.15, stalled=False, echo=False)
    drive(0.35, stalled=False)
    during = [m for m in g.setpoints if t_stall + 0.2 < g.sent(m) < t_resume]
    after = [m for m in g.setpoints if t_resume < g.sent(m) < t_resume + 0.15]
    p_arm = MODEL.fk(arm)[:3, 3]

    def off(m) -> float:
        return float(np.linalg.norm(MODEL.fk(m.points[0].positions)[:3, 3] - p_arm))

    ran, back = max(map(off, during)), min(map(off, after))
    print(
        f'setpoint ran {ran * 1e3:.1f} mm ahead during the stall; {back * 1e3:.1f} mm from '
        'the arm at the resync'
    )
    assert len(during) > 50 and ran < 0.01  # held (main: 100 mm, at the twist's 0.1 m/s)
    assert back < 0.003  # no lurch: it restarts where the arm is
    ros.spin_until(
        lambda: int(g.last_counts().get('resyncs_after_stale_state', 0)) >= 1, 3, 'the resync'
    )
    assert int(g.last_counts()['stale_state_cycles']) > 50
    assert 'joint_states' in ros.log(g.proc) and 'holding' in ros.log(g.proc)


def test_twists_in_the_vehicles_frame_through_the_mount_on_tf_static(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    # base_link -> raptor_base turned 90 deg about z: base_link's +x is raptor_base's -y
    half = 2**-0.5
    mount = FrameTransform('base_link', 'raptor_base', (1.0, 0.0, 0.3), (0.0, 0.0, half, half))
    pub = ros.node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    pub.publish(TFMessage(transforms=[transform_msg(mount, ros.node.get_clock().now().to_msg())]))
    g.start_running()
    ros.spin_until(lambda: int(g.last_counts().get('tf_transforms', 0)) >= 2, 10, 'the mount')
    g.stream_twist([0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0, frame='base_link')
    ros.spin_for(0.3)
    moved = MODEL.fk(g.setpoints[-1].points[0].positions)[:3, 3] - MODEL.fk(Q_WORK)[:3, 3]
    print(f'a base_link +x twist moved the tool {np.round(moved, 4)} in raptor_base')
    assert moved[1] < -0.035 and abs(moved[0]) < 3e-3 and abs(moved[2]) < 3e-3
    g.stream_twist([0.05, 0.0, 0.0, 0.0, 0.0, 0.0], 0.2, frame='seabed')  # not in the tree
    ros.spin_until(
        lambda: int(g.last_counts().get('twists_rejected_frame', 0)) >= 5, 3, 'refused frames'
    )


def test_bad_tf_and_bad_odometry_are_counted_and_never_move_the_arm(ros):
    g = Graph(ros, 'resync_threshold:=0.0', 'follow_error:=0.0', 'stabilise:=true')
    g.start_running()
    tf = ros.node.create_publisher(TFMessage, '/tf', 10)
    odom = ros.node.create_publisher(Odometry, '/raptor/vehicle_odometry', 10)
    ros.spin_until(lambda: odom.get_subscription_count() > 0, 10, 'vehicle_odometry subscriber')
    stamp = ros.node.get_clock().now().to_msg()
    bad_tf = [
        FrameTransform('base_link', 'base_link', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        FrameTransform('world', 'base_link', (float('nan'), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        FrameTransform('world', 'base_link', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 3.0)),
    ]
    tf.publish(TFMessage(transforms=[transform_msg(f, stamp) for f in bad_tf]))
    for z, w, vz in ((float('nan'), 1.0, 0.0), (0.0, 5.0, 0.0), (0.0, 1.0, 50.0)):
        msg = Odometry(child_frame_id='base_link')
        msg.header.stamp, msg.header.frame_id = ros.node.get_clock().now().to_msg(), 'world'
        msg.pose.pose.position.z, msg.pose.pose.orientation.w = z, w
        msg.twist.twist.linear.z = vz
        odom.publish(msg)
        ros.spin_for(0.1)
    ros.spin_until(
        lambda: (
            g.last_counts().get('odometry_rejected') == '3'
            and g.last_counts().get('tf_rejected') == '3'
        ),
        5,
        'the refusals counted',
    )
    c = g.last_counts()
    assert c['odometry'] == '0' and c['stabilising'].startswith(
        'not stabilising: no vehicle_odometry'
    )
    for m in g.setpoints:
        np.testing.assert_allclose(m.points[0].positions, Q_WORK, atol=1e-12)
    log = ros.log(g.proc)
    assert 'vehicle_odometry rejected: non-finite' in log and 'transform refused' in log, log
