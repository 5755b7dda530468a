"""The `ros` fixture (conftest.RosTestGraph) leaves nothing of a test in the graph.

A test that fails between adding a node of its own (a second writer) and destroying it kept that
node's publisher in the graph for the rest of the session (the failure's traceback holds it): 27
later graph tests then met an `/intruder` on effort_cmd. The teardown now destroys every node the
test added to the executor.
"""

import rclpy
from std_msgs.msg import Float64MultiArray

from conftest import RosTestGraph


def test_a_node_the_test_left_behind_is_destroyed_at_teardown(ros, tmp_path):
    other = RosTestGraph(tmp_path / 'other')
    left = rclpy.create_node('left_behind', context=other.context)
    other.executor.add_node(left)
    publisher = left.create_publisher(Float64MultiArray, '/left_behind/effort_cmd', 10)
    ros.spin_until(
        lambda: ros.node.count_publishers('/left_behind/effort_cmd') == 1, 10, 'the publisher'
    )
    other.shutdown()  # the test's node and publisher stay referenced here, as in a traceback
    ros.spin_until(
        lambda: ros.node.count_publishers('/left_behind/effort_cmd') == 0,
        10,
        'the publisher to go',
    )
    assert publisher is not None and left is not None
