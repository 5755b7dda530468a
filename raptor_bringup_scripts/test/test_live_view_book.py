"""live_view's bookkeeping without ROS: channels and subscribers, publish policy, parameters."""

import pytest
from rcl_interfaces.msg import ParameterValue

from raptor_bringup_scripts.live import live_view as lv

JS = 'sensor_msgs/msg/JointState'


def test_a_topic_is_subscribed_from_the_first_client_to_the_last():
    book = lv.ChannelBook()
    added, gone, back = book.update({'/raptor/joint_states': JS, '/tf': 'tf2_msgs/msg/TFMessage'})
    assert (
        added == [('/raptor/joint_states', JS), ('/tf', 'tf2_msgs/msg/TFMessage')]
        and gone == back == []
    )
    book.bind('/raptor/joint_states', 1)
    book.bind('/tf', 2)
    assert book.update({'/raptor/joint_states': JS, '/tf': 'tf2_msgs/msg/TFMessage'}) == (
        [],
        [],
        [],
    )
    assert book.subscribe(10, 1) == '/raptor/joint_states'  # first client: subscribe in ROS
    assert book.subscribe(11, 1) is None
    assert book.subscribe(10, 1) is None  # the same client again
    assert book.unsubscribe(10, 1) is None
    assert book.unsubscribe(10, 1) is None  # not subscribed any more
    assert book.subscribed() == ['/raptor/joint_states']
    assert book.unsubscribe(11, 1) == '/raptor/joint_states'  # last client: unsubscribe
    assert book.subscribed() == []
    assert book.subscribe(10, 99) is None and book.unsubscribe(10, 99) is None  # unknown channel


def test_a_vanished_topic_keeps_its_channel_and_clients_and_a_retyped_one_gets_a_new_channel():
    book = lv.ChannelBook(excluded={'/rosout'})
    book.update({'/a': JS, '/rosout': 'rcl_interfaces/msg/Log'})
    assert list(book.topics) == ['/a']
    book.bind('/a', 1)
    assert book.subscribe(5, 1) == '/a'
    assert book.update({}) == ([], ['/a'], [])  # gone: unsubscribe in ROS, the channel stays
    assert book.subscribed() == [] and book.topic_of(1) == '/a'
    assert (
        book.subscribe(6, 1) is None and book.unsubscribe(6, 1) is None
    )  # absent: nothing in ROS
    assert book.update({'/a': JS}) == ([], [], ['/a'])  # back, with client 5 still subscribed
    assert book.subscribed() == ['/a']
    assert book.update({'/a': 'std_msgs/msg/String'}) == (
        [('/a', 'std_msgs/msg/String')],
        ['/a'],
        [],
    )
    assert book.topic_of(1) is None and book.subscribe(5, 1) is None  # the old channel is unbound
    book.bind('/a', 2)
    assert book.subscribe(5, 2) == '/a'
    only = lv.ChannelBook(wanted={'/b'})
    assert only.update({'/a': JS, '/b': JS}) == ([('/b', JS)], [], [])


def test_client_publishing_policy():
    graph = {
        '/raptor/twist_cmd': [lv.TWIST_STAMPED],
        '/raptor/joy': ['sensor_msgs/msg/Joy'],
        '/raptor/effort_cmd': ['std_msgs/msg/Float64MultiArray'],
    }
    allowed = {lv.resolve(t, '/raptor') for t in ('twist_cmd', 'joy')}
    off = lv.PublishPolicy(False, allowed)
    assert isinstance(
        off.decide('/raptor/twist_cmd', lv.TWIST_STAMPED, 'cdr', '/raptor', graph), lv.Refuse
    )
    on = lv.PublishPolicy(True, allowed)
    assert on.decide(
        'twist_cmd', 'geometry_msgs/TwistStamped', 'cdr', '/raptor', graph
    ) == lv.Accept('/raptor/twist_cmd', lv.TWIST_STAMPED)
    assert on.decide(
        '/raptor/twist_cmd', 'geometry_msgs/msg/Twist', 'cdr', '/raptor', graph
    ) == lv.Accept('/raptor/twist_cmd', lv.TWIST_STAMPED, wrap_twist=True)
    assert on.decide('/raptor/joy', 'sensor_msgs/msg/Joy', 'cdr', '/raptor', graph) == lv.Accept(
        '/raptor/joy', 'sensor_msgs/msg/Joy'
    )
    refused = [
        on.decide('/raptor/effort_cmd', 'std_msgs/msg/Float64MultiArray', 'cdr', '/raptor', graph),
        on.decide('/raptor/twist_cmd', lv.TWIST_STAMPED, 'json', '/raptor', graph),
        on.decide('/raptor/joy', lv.TWIST, 'cdr', '/raptor', graph),
        on.decide('/raptor/joy', 'sensor_msgs/msg/Joy', 'cdr', '/raptor', {}),
    ]
    assert all(isinstance(r, lv.Refuse) for r in refused)
    assert [r.retry for r in refused] == [
        False,
        False,
        False,
        True,
    ]  # the last: nobody uses it yet


def test_parameter_names_and_values():
    assert lv.split_param_name('/raptor/joy_to_twist.scale_linear.x') == (
        '/raptor/joy_to_twist',
        'scale_linear.x',
    )
    assert (
        lv.split_param_name('no_node') is None and lv.split_param_name('/raptor/dls_ik.') is None
    )
    assert lv.param_name('/raptor/dls_ik', 'damping') == '/raptor/dls_ik.damping'
    assert lv.to_ros(1, lv.DOUBLE) == (lv.DOUBLE, 1.0)
    assert lv.to_ros(2.0, lv.INTEGER) == (lv.INTEGER, 2)
    assert lv.to_ros([1, 2.5], lv.DOUBLE_ARRAY) == (lv.DOUBLE_ARRAY, [1.0, 2.5])
    assert lv.to_ros(True, lv.NOT_SET) == (lv.BOOL, True)
    assert lv.to_ros(['a'], lv.NOT_SET) == (lv.STRING_ARRAY, ['a'])
    for value, kind in (
        (True, lv.DOUBLE),
        ('x', lv.INTEGER),
        (float('nan'), lv.DOUBLE),
        (2.5, lv.INTEGER),
        ([1, 'a'], lv.INTEGER_ARRAY),
        (None, lv.NOT_SET),
    ):
        with pytest.raises(ValueError):
            lv.to_ros(value, kind)
    v = ParameterValue(type=lv.DOUBLE_ARRAY, double_array_value=[0.5, 1.0])
    assert lv.from_ros(v) == (lv.DOUBLE_ARRAY, [0.5, 1.0])
    assert lv.from_ros(ParameterValue(type=lv.STRING, string_value='s')) == (lv.STRING, 's')
    assert lv.from_ros(ParameterValue()) == (lv.NOT_SET, None)
    kind, value = lv.to_ros(0.25, lv.DOUBLE)
    pv = ParameterValue(type=kind)
    setattr(pv, lv.field_name(kind), value)
    assert lv.from_ros(pv) == (lv.DOUBLE, 0.25)


def test_the_foxglove_layout_shows_topics_the_graph_publishes():
    import json
    from pathlib import Path
    import re

    from raptor_bringup_scripts.recording.msg_definitions import message_class

    layout = json.loads(
        (Path(__file__).parents[1] / 'config' / 'foxglove_layout.json').read_text()
    )
    panels = layout['configById']

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)
    types = {
        '/raptor/joint_states': 'sensor_msgs/msg/JointState',
        '/raptor/joint_setpoint': 'trajectory_msgs/msg/JointTrajectory',
        '/raptor/effort_cmd': 'std_msgs/msg/Float64MultiArray',
    }
    paths = [
        p['value']
        for name, cfg in panels.items()
        if name.startswith('Plot!')
        for p in cfg['paths']
    ]
    assert len(paths) == 18
    for path in paths:
        topic, first_field = re.match(r'(/[\w/]+)\.(\w+)', path).groups()
        assert first_field in message_class(types[topic]).get_fields_and_field_types(), path
    urdf = panels['3D!raptor']['layers']['raptor-urdf']
    assert (urdf['layerId'], urdf['sourceType'], urdf['topic']) == (
        'foxglove.Urdf',
        'topic',
        '/raptor/robot_description',
    )
    assert panels['3D!raptor']['followTf'] == 'raptor_base'
    assert panels['DiagnosticSummary!raptor']['topicToRender'] == '/diagnostics'
