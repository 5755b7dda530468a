"""robot_description_publisher as its own process; a late subscriber gets the URDF.

Run on both executors `run_node` can use (the EventsExecutor, rclpy's default
SingleThreadedExecutor), each ending cleanly on SIGINT.
"""

import pytest
from std_msgs.msg import String

from raptor_description.ros.node import events_executor_class, LATCHED_QOS
from raptor_description.urdf_gen import load_urdf_text


@pytest.mark.parametrize('executor', ['events', 'single'])
def test_late_subscriber_receives_urdf(ros, executor):
    proc = ros.start(
        ['robot_description_publisher', '--ros-args', '-r', '__ns:=/raptor'],
        env={'RAPTOR_EXECUTOR': executor},
    )
    # Wait until the publisher exists and has published, then subscribe late.
    ros.spin_until(
        lambda: ros.node.count_publishers('/raptor/robot_description') > 0,
        20,
        'robot_description publisher',
    )
    ros.spin_for(1.0)
    assert proc.poll() is None, ros.log(proc)
    got = []
    ros.node.create_subscription(String, '/raptor/robot_description', got.append, LATCHED_QOS)
    ros.spin_until(lambda: got, 10, 'latched URDF')
    assert got[0].data == load_urdf_text()
    assert ros.stop(proc) == 0, ros.log(proc)


def test_executor_choice(monkeypatch):
    """The EventsExecutor by default (this rclpy has it); RAPTOR_EXECUTOR=single opts out."""
    monkeypatch.delenv('RAPTOR_EXECUTOR', raising=False)
    assert events_executor_class().__name__ == 'EventsExecutor'
    monkeypatch.setenv('RAPTOR_EXECUTOR', 'single')
    assert events_executor_class() is None
