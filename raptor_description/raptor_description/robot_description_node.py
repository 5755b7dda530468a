"""Node `robot_description_publisher`: the URDF on `robot_description` (latched)."""

from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from std_msgs.msg import String

from raptor_description.ros.node import LATCHED_QOS, Params, ParamSpec, run_node
from raptor_description.urdf_gen import default_urdf_path


def _readable(path: str) -> str | None:
    return None if not path or Path(path).is_file() else f'urdf_path: {path} is not a file'


SPECS = [
    ParamSpec(
        'urdf_path',
        '',
        'URDF file to publish; empty = the packaged raptor.urdf.',
        check=_readable,
        read_only=True,
    ),
]


class RobotDescriptionPublisher(Node):
    """Publishes the URDF once, transient local, so that late joiners receive it."""

    def __init__(self) -> None:
        super().__init__('robot_description_publisher')
        self.params = Params(self, SPECS)
        path = Path(self.params.urdf_path) if self.params.urdf_path else default_urdf_path()
        self._pub = self.create_publisher(String, 'robot_description', LATCHED_QOS)
        text = path.read_text(encoding='utf-8')
        self._pub.publish(String(data=text))
        self.get_logger().info(f'published {path} ({len(text)} bytes) on {self._pub.topic_name}')


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(RobotDescriptionPublisher, args)
