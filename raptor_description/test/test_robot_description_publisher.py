"""robot_description_publisher as its own process; a late subscriber gets the URDF."""
from std_msgs.msg import String

from raptor_description.ros_node import LATCHED_QOS
from raptor_description.urdf_gen import load_urdf_text


def test_late_subscriber_receives_urdf(ros):
    proc = ros.start(['robot_description_publisher', '--ros-args', '-r', '__ns:=/raptor'])
    # Wait until the publisher exists and has published, then subscribe late.
    ros.spin_until(lambda: ros.node.count_publishers('/raptor/robot_description') > 0, 20,
                   'robot_description publisher')
    ros.spin_for(1.0)
    assert proc.poll() is None, ros.log(proc)
    got = []
    ros.node.create_subscription(String, '/raptor/robot_description', got.append, LATCHED_QOS)
    ros.spin_until(lambda: got, 10, 'latched URDF')
    assert got[0].data == load_urdf_text()
