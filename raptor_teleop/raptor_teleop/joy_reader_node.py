"""Node `joy_reader`: a Linux joystick device (/dev/input/jsN) -> sensor_msgs/Joy on `joy`.

Our own small reader (there is no ROS `joy` package here); device handling lives
in `joystick_device` (no rclpy). Axes are normalized to -1..1; with `invert_axes`
(default, as the ROS joy driver) stick up and stick left read +1.
"""

from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import Joy

from raptor_description.ros.node import DiagnosticsPublisher, OK, Params, ParamSpec, run_node, WARN
from raptor_teleop.joystick_device import JoystickReader, normalize_axis
from raptor_teleop.messages import joy_message

SPECS = [
    ParamSpec('device', '/dev/input/js0', 'Joystick device file.', read_only=True),
    ParamSpec(
        'autorepeat_rate',
        20.0,
        'Republish rate while a button or axis is held [Hz]; 0 = off.',
        min=0.0,
        max=1000.0,
        read_only=True,
    ),
    ParamSpec(
        'retry_period',
        1.0,
        'Reopen a missing/unplugged device every this many s.',
        min=0.05,
        max=60.0,
        read_only=True,
    ),
    ParamSpec(
        'poll_rate',
        200.0,
        'Device polling rate [Hz] (latency <= 1/poll_rate).',
        min=1.0,
        max=2000.0,
        read_only=True,
    ),
    ParamSpec('invert_axes', True, 'Negate axes (ROS joy convention: stick up/left = +1).'),
    ParamSpec('frame_id', 'joy', 'header.frame_id of the Joy messages.'),
]


class JoyReader(Node):
    """Polls the device without blocking.

    Publishes on change and at the autorepeat rate while held.
    """

    def __init__(self) -> None:
        super().__init__('joy_reader')
        self.params = Params(self, SPECS)
        self._reader = JoystickReader(
            self.params.device, self.params.retry_period, self.params.autorepeat_rate
        )
        self._published = 0
        self._pub = self.create_publisher(Joy, 'joy', 10)
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(1.0 / self.params.poll_rate, self._poll)
        self.create_timer(1.0, self._publish_diagnostics)

    def _poll(self) -> None:
        now = self.get_clock().now()
        result = self._reader.poll(now.nanoseconds * 1e-9)
        for line in result.log:
            self.get_logger().info(line)
        for line in result.warn:
            self.get_logger().warning(line)
        if result.publish:
            state = self._reader.state
            axes = [normalize_axis(v, self.params.invert_axes) for v in state.axes]
            self._pub.publish(joy_message(axes, state.buttons, now.to_msg(), self.params.frame_id))
            self._published += 1

    def _publish_diagnostics(self) -> None:
        r = self._reader
        values = {
            'device': r.path,
            'connected': r.connected,
            'events': r.events,
            'published': self._published,
            'disconnects': r.disconnects,
            'axes': len(r.state.axes),
            'buttons': len(r.state.buttons),
        }
        if r.connected:
            self._diag.publish(OK, f'reading {r.path}', values)
        else:
            self._diag.publish(WARN, f'{r.path} not available, retrying', values)

    def close(self) -> None:
        """Release the device."""
        self._reader.close()


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(JoyReader, args)
