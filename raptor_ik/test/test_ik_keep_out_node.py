"""dls_ik's keep-out: the latched volume markers, the clearance state, /diagnostics, a bad file."""

import math
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray
import yaml

from raptor_description.ros.node import ERROR, level_value, OK, WARN
from raptor_dynamics.model import RaptorModel
from raptor_ik.experiments import keep_out_scenario as scenario
from raptor_ik.keep_out import KeepOut, load_keep_out

YAML = Path(__file__).resolve().parents[1] / 'config' / 'dls_ik.yaml'
MODEL = RaptorModel.default()
NAMES = list(MODEL.joint_names)
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def _start(ros, *params):
    args = ['dls_ik', '--ros-args', '-r', '__ns:=/raptor', '--params-file', str(YAML)]
    for p in ('state_timeout:=0.5', *params):  # the probe streams joint_states at 50 Hz
        args += ['-p', p]
    return ros.start(args)


def test_markers_are_latched_and_the_clearance_follows_the_arm_to_the_margin(ros):
    _start(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    node = ros.node
    setpoints, clearance, diags = [], [], []
    node.create_subscription(
        JointTrajectory, '/raptor/teleop/joint_setpoint', setpoints.append, 100
    )
    node.create_subscription(DiagnosticArray, '/raptor/keep_out_clearance', clearance.append, 100)
    node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: diags.extend(s for s in m.status if s.name.endswith('dls_ik')),
        100,
    )
    js = node.create_publisher(JointState, '/raptor/joint_states', 10)
    tw = node.create_publisher(TwistStamped, '/raptor/twist_cmd', 10)
    ros.spin_until(
        lambda: (
            node.count_publishers('/raptor/keep_out_markers') > 0
            and node.count_subscribers('/raptor/twist_cmd') > 0
        ),
        30,
        'dls_ik up',
    )
    # A late subscriber still gets the volumes (transient local).
    time.sleep(0.5)
    markers = []
    node.create_subscription(MarkerArray, '/raptor/keep_out_markers', markers.append, LATCHED)
    ros.spin_until(lambda: markers, 10, 'keep_out_markers')
    volumes = load_keep_out()
    shapes = [m for m in markers[0].markers if m.ns == 'keep_out']
    labels = [m for m in markers[0].markers if m.ns == 'keep_out_labels']
    assert len(shapes) == len(volumes) == len(labels)
    assert {m.text for m in labels} == {v.name for v in volumes}
    kinds = {v.name: v.type for v in volumes}
    expected = {
        'box': Marker.CUBE,
        'sphere': Marker.SPHERE,
        'cylinder': Marker.CYLINDER,
        'half_space': Marker.CUBE,
    }
    for shape, v in zip(shapes, volumes):
        assert shape.header.frame_id == 'raptor_base' and shape.type == expected[kinds[v.name]]
        assert shape.pose.position.x == v.xyz[0] or v.type == 'half_space'

    case = next(c for c in scenario.CASES if c.target == 'skid_plane')
    js.publish(JointState(name=NAMES, position=list(case.q0)))
    ros.spin_until(
        lambda: any(s.message.startswith('idle') for s in diags), 10, 'dls_ik initialised, idle'
    )
    assert not setpoints  # idle: dls_ik leaves the arm to its owner
    for _ in range(200):  # 4 s of full stick down, into the skid plane
        msg = TwistStamped()
        msg.header.frame_id = 'raptor_base'
        msg.twist.linear.z = -0.2
        tw.publish(msg)
        # the arm follows its setpoints (held at q0, dls_ik would resync once 0.2 rad apart)
        q = list(setpoints[-1].points[0].positions) if setpoints else list(case.q0)
        js.publish(JointState(name=NAMES, position=q))
        ros.spin_for(0.02)
    probe = KeepOut(MODEL, volumes)
    pairs = scenario.target_pairs(probe, 'skid_plane')
    distances = [probe.distances(np.array(m.points[0].positions))[pairs].min() for m in setpoints]
    assert min(distances) >= 0.05 - 1e-3 and distances[-1] < 0.055, (min(distances), distances[-1])
    last = {v.key: v.value for v in clearance[-1].status[0].values}
    assert (last['link'], last['obstacle']) == ('raptor_tool', 'skid_plane')
    assert abs(float(last['distance']) - distances[-1]) < 5e-3
    assert last['safety_margin'] == '0.05' and last['slowdown_distance'] == '0.15'
    levels = [level_value(s.status[0].level) for s in clearance]
    assert levels[0] == level_value(OK) and levels[-1] == level_value(
        WARN
    )  # WARN within the slow-down distance
    assert any(
        s.message.startswith('slowed near keep-out: raptor_tool - skid_plane') for s in diags
    )
    values = {v.key: v.value for v in diags[-1].values}
    assert (
        values['keep_out_closest'] == 'raptor_tool - skid_plane'
        and int(values['keep_out_cycles']) > 10
    )


def test_a_bad_keep_out_file_stops_the_node_naming_the_entry_and_the_field(ros, tmp_path):
    bad = tmp_path / 'keep_out.yaml'
    bad.write_text(
        yaml.safe_dump(
            {
                'keep_out': [
                    {
                        'name': 'frame',
                        'type': 'box',
                        'pose': {'xyz': [-1, 0, 0]},
                        'size': [1, 1, 1],
                    },
                    {
                        'name': 'camera',
                        'type': 'cylinder',
                        'pose': {'xyz': [0.4, 0, -0.2]},
                        'radius': -0.07,
                        'length': 0.2,
                    },
                ]
            }
        )
    )
    proc = _start(ros, f'keep_out_file:={bad}')
    deadline = time.monotonic() + 30
    while proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert proc.returncode not in (None, 0)
    assert f"{bad}: keep_out[1] 'camera': radius: must be > 0 m, got -0.07" in ros.log(proc)


def test_an_arm_inside_a_volume_is_an_error_on_diagnostics(ros):
    _start(ros, 'resync_threshold:=0.0', 'follow_error:=0.0')
    node = ros.node
    diags = []
    node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: diags.extend(s for s in m.status if s.name.endswith('dls_ik')),
        100,
    )
    js = node.create_publisher(JointState, '/raptor/joint_states', 10)
    ros.spin_until(lambda: node.count_subscribers('/raptor/joint_states') > 0, 30, 'dls_ik up')
    inside = [
        0.0,
        -1.2,
        -0.5,
        -0.02,
        -math.pi / 2,
        0.0,
    ]  # links in the tool tray, below the skid plane
    ros.spin_until(
        lambda: (
            js.publish(JointState(name=NAMES, position=inside))
            or any(
                s.message.startswith('inside keep-out: raptor_tool - skid_plane overlap by 0.6')
                for s in diags
            )
        ),
        20,
        'ERROR inside keep-out',
    )
    error = next(s for s in diags if s.message.startswith('inside keep-out'))
    assert level_value(error.level) == level_value(ERROR)
