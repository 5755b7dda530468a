"""Node `rs485_driver`: the topside master of the RS-485 link to the arm.

Sub `effort_cmd` (Float64MultiArray, 6 efforts [N m]), or with `command_mode` position
`joint_setpoint` (trajectory_msgs/JointTrajectory, one point, joints by name), and
`gripper_cmd` (std_msgs/Float64, the jaw's rate: -1 close .. +1 open; refused unless finite and
in [-1, 1], 0 sent when none for `gripper_timeout`, when disarmed and on link loss); pub
`joint_states` (positions only, as the arm reports them: the six joints and the jaw's opening
[m]); service `~/arm` (std_srvs/SetBool);
`/diagnostics`. Serial I/O runs in its own thread around the pure DriverCore;
every core access holds one lock. A second publisher on the command topic (effort_cmd, or
joint_setpoint in position mode) or on gripper_cmd (ros.writer_guard) disarms (ERROR naming the
writers); ~/arm is refused until each has one writer again.
"""

from __future__ import annotations

import threading
import time

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory

from raptor_description.command_limits import capped_by, FIRST_COMMAND_LOG
from raptor_description.config import load_config
from raptor_description.loop_monitor import LoopMonitor
from raptor_description.message_caps import (
    MAX_EFFORT_CMD_BYTES,
    MAX_TRAJECTORY_BYTES,
    size_problem,
    trajectory_problem,
)
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    lean_publisher,
    lean_subscription,
    loop_rate_line,
    loop_rate_spec,
    OK,
    Params,
    ParamSpec,
    WARN,
    with_loop_status,
)
from raptor_description.ros.params import setting_specs
from raptor_description.ros.pressures_msg import PRESSURES_LAYOUT
from raptor_description.ros.writer_guard import WriterFault, WriterGuard
from raptor_driver.codec import FrameCodec
from raptor_driver.driver_config import check_timing, DriverConfig
from raptor_driver.driver_core import DriverCore, LinkState
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.serial_io_node import run_serial_io_node, serial_specs, SerialIoNode

#: The packaged arm (raptor.yaml): the defaults of the parameters below.
_ARM = load_config()

#: DriverConfig's timeouts and line timing, as parameters (set at start).
TIMING = ('response_timeout', 'turnaround', 'link_timeout', 'command_timeout')

SPECS = [
    *serial_specs('/dev/ttyUSB0', 'Serial device path or pyserial URL (loop://, a pty).'),
    loop_rate_spec('cycle_rate', 'Poll cycles per second [Hz].', max_rate=5000.0),
    *setting_specs(DriverConfig(), TIMING, read_only=TIMING),
    ParamSpec(
        'effort_limit',
        list(_ARM.joints.effort),
        "Per-joint |effort| limit [N m]; commands outside are refused. At most the arm's own "
        '(raptor.yaml).',
        check=capped_by('effort_limit', _ARM.joints.effort, 'N m'),
    ),
    ParamSpec(
        'position_margin',
        0.5,
        'Telemetry outside the joint limits by more than this is rejected as implausible [rad].',
        min=0.0,
        max=10.0,
        read_only=True,
    ),
    *setting_specs(DriverConfig(), ('gripper_timeout',), read_only=('gripper_timeout',)),
    ParamSpec(
        'jaw_margin',
        0.02,
        'Telemetry with a jaw opening outside the jaw limits by more than '
        'this is rejected as implausible [m].',
        min=0.0,
        max=1.0,
        read_only=True,
    ),
    *setting_specs(DriverConfig(), ('command_mode',), read_only=('command_mode',)),
]


class Rs485Driver(SerialIoNode):
    """Polls the arm over a serial port; arms only on request and with valid telemetry."""

    def __init__(self) -> None:
        super().__init__('rs485_driver')
        arm_cfg = load_config()
        self._names = list(arm_cfg.joints.names)
        self._limits = (arm_cfg.joints.position_lower, arm_cfg.joints.position_upper)
        self._jaw = arm_cfg.jaw
        self._state_names = [*self._names, self._jaw.name]
        self._velocity_limit = tuple(arm_cfg.joints.velocity)
        self.params = Params(
            self,
            SPECS,
            cross_check=self._cross_check,
            on_change=self._on_change,
        )
        p = self.params
        self._codec = FrameCodec(load_frame_spec(p.frame_spec or None))
        self._commanded = False  # a command accepted (FIRST_COMMAND_LOG)
        self._core = DriverCore(self._codec, self._config(p.as_dict()), t0=time.monotonic())
        self._lock = threading.Lock()
        self._diag_lock = threading.Lock()
        self._loop = LoopMonitor(p.cycle_rate)  # telemetry answers per second
        self._transport = self.open_port()
        self._js_pub = lean_publisher(self, JointState, 'joint_states', 10)
        self._diag = DiagnosticsPublisher(self)
        if p.command_mode == 'position':
            lean_subscription(
                self, JointTrajectory, 'joint_setpoint', self._on_setpoint_bytes, 10, raw=True
            )
            command_topic = 'joint_setpoint'
        else:
            lean_subscription(
                self, Float64MultiArray, 'effort_cmd', self._on_effort_bytes, 10, raw=True
            )
            command_topic = 'effort_cmd'
        # One writer of the arm's command, of the jaw's and of the valves': a second one disarms.
        self._command_guard = WriterGuard(self, command_topic, self._on_writer_fault)
        lean_subscription(self, Float64, 'gripper_cmd', self._on_gripper, 10)
        self._gripper_guard = WriterGuard(self, 'gripper_cmd', self._on_writer_fault)
        # the actuator identification experiments: raw valve commands (one writer too),
        # pressures back
        lean_subscription(self, Float64MultiArray, 'valve_cmd', self._on_valve_bytes, 10, raw=True)
        self._valve_guard = WriterGuard(self, 'valve_cmd', self._on_writer_fault)
        self._pressures_pub = lean_publisher(self, Float64MultiArray, 'hydraulic_pressures', 10)
        self._writer_guards = (self._command_guard, self._gripper_guard, self._valve_guard)
        self.create_service(SetBool, '~/arm', self._on_arm)
        self.create_timer(1.0 / p.diagnostics_rate, self._publish_diagnostics)
        self.start_io()
        self.get_logger().info(
            f'polling {p.port} at {p.baud} baud, {p.cycle_rate:g} Hz, {p.command_mode} mode; '
            'disarmed'
        )
        self.get_logger().info(loop_rate_line(p.cycle_rate, 'cycle_rate'))

    # ---- parameters ----------------------------------------------------------
    def _config(self, v: dict) -> DriverConfig:
        m = v['position_margin']
        return DriverConfig(
            cycle_period=1.0 / v['cycle_rate'],
            response_timeout=v['response_timeout'],
            turnaround=v['turnaround'],
            link_timeout=v['link_timeout'],
            command_timeout=v['command_timeout'],
            effort_limit=tuple(v['effort_limit']),
            position_lower=tuple(x - m for x in self._limits[0]),
            position_upper=tuple(x + m for x in self._limits[1]),
            command_mode=v['command_mode'],
            setpoint_lower=tuple(self._limits[0]),
            setpoint_upper=tuple(self._limits[1]),
            velocity_limit=self._velocity_limit,
            gripper_timeout=v['gripper_timeout'],
            jaw_lower=self._jaw.position_lower - v['jaw_margin'],
            jaw_upper=self._jaw.position_upper + v['jaw_margin'],
            joint_names=tuple(self._names),
        )

    def _cross_check(self, v: dict) -> str | None:
        return check_timing(
            self._config(v), FrameCodec(load_frame_spec(v['frame_spec'] or None)), v['baud']
        )

    def _on_change(self, names: set[str]) -> None:
        if 'effort_limit' in names:
            with self._lock:
                self._core.set_effort_limit(self.params.effort_limit)

    # ---- ROS callbacks (executor thread) -------------------------------------
    def _on_writer_fault(self, fault: WriterFault) -> None:
        """Disarm on a second writer; arming is refused until one is left."""
        with self._lock:
            self._core.request_arm(False, time.monotonic())
        self.get_logger().error('disarmed (one-writer fault); ~/arm refused while it lasts')
        self._publish_diagnostics()

    def _writer_fault(self) -> str | None:
        """Return the first latched one-writer fault in words, or None."""
        return next((g.problem() for g in self._writer_guards if g.fault), None)

    def _on_effort_bytes(self, data: bytes) -> None:
        """Cap the command's size (message_caps) before it is read; refuse a second writer."""
        if not self._command_guard.admit():
            return  # a second writer: disarmed
        reason = size_problem(data, MAX_EFFORT_CMD_BYTES, 'effort_cmd')
        with self._lock:
            if reason:
                self._core.refuse_effort(reason)
            else:
                msg = deserialize_message(data, Float64MultiArray)
                reason = self._core.set_effort(msg.data, time.monotonic())
        if reason:
            self.get_logger().warn(f'effort_cmd refused: {reason}', throttle_duration_sec=1.0)
        else:
            self._log_first_command('effort_cmd')

    def _on_valve_bytes(self, data: bytes) -> None:
        """valve_cmd as effort_cmd: size capped before it is read, a second writer refused."""
        if not self._valve_guard.admit():
            return  # a second writer: disarmed
        reason = size_problem(data, MAX_EFFORT_CMD_BYTES, 'valve_cmd')
        with self._lock:
            if reason:
                self._core.refuse_valve(reason)
            else:
                msg = deserialize_message(data, Float64MultiArray)
                reason = self._core.set_valve(list(msg.data), time.monotonic())
        if reason:
            self.get_logger().warn(f'valve_cmd refused: {reason}', throttle_duration_sec=1.0)

    def _on_gripper(self, msg: Float64) -> None:
        if not self._gripper_guard.admit():
            return  # a second writer: disarmed
        with self._lock:
            reason = self._core.set_gripper(msg.data, time.monotonic())
        if reason:
            self.get_logger().warn(f'gripper_cmd refused: {reason}', throttle_duration_sec=1.0)

    def _on_setpoint_bytes(self, data: bytes) -> None:
        """Cap the setpoint's size and counts (message_caps) before any point is read."""
        reason = size_problem(data, MAX_TRAJECTORY_BYTES, 'joint_setpoint')
        msg = None if reason else deserialize_message(data, JointTrajectory)
        reason = reason or trajectory_problem(msg)
        if reason:
            with self._lock:
                self._core.refuse_setpoint(reason)
            self.get_logger().warn(f'joint_setpoint refused: {reason}', throttle_duration_sec=1.0)
            return
        self._on_setpoint(msg)

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        if not self._command_guard.admit():
            return  # a second writer: disarmed
        with self._lock:
            reason = self._core.accept_setpoint(msg.joint_names, msg.points, time.monotonic())
        if reason:
            self.get_logger().warn(f'joint_setpoint refused: {reason}', throttle_duration_sec=1.0)
        else:
            self._log_first_command('joint_setpoint')

    def _log_first_command(self, topic: str) -> None:
        if not self._commanded:
            self._commanded = True
            self.get_logger().info(FIRST_COMMAND_LOG.format(topic=topic))

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        cleared = (
            [g.reset() for g in self._writer_guards] if request.data else []
        )  # each looks again
        if not all(cleared):
            response.success, response.message = False, f'refused: {self._writer_fault()}'
            self.get_logger().warning(f'~/arm true: {response.message}')
            return response
        with self._lock:
            response.success, response.message = self._core.request_arm(
                request.data, time.monotonic()
            )
        self.get_logger().info(f'~/arm {request.data}: {response.message}')
        self._publish_diagnostics()
        return response

    def _publish_diagnostics(self) -> None:
        with self._lock:
            now = time.monotonic()
            values = self._core.status(now)
            link, armed = self._core.link, self._core.armed
            degraded = self._core.degraded
            since = self._core.since_valid(now)
            loop = self._loop.status(now)
        if link is LinkState.LOST:
            level, text = (
                ERROR,
                f'link lost: no valid telemetry for {since * 1e3:.0f} ms; disarmed',
            )
        elif link is LinkState.WAITING:
            level, text = WARN, 'waiting for telemetry; disarmed'
        elif degraded:
            level, text = WARN, f'link degraded: {degraded}; connected, disarmed'
        else:
            level, text = OK, 'armed' if armed else 'connected, disarmed'
        level, text, values = with_loop_status(level, text, values, loop)
        port = self._transport
        values.update(port_losses=port.losses, port_reopens=port.reopens)
        if not port.is_open:
            level, text = ERROR, f'serial port {port.url} lost, reopening; {text}'
        for guard in self._writer_guards:
            values.update(guard.values())
        fault = self._writer_fault()
        if fault:
            level, text = ERROR, f'{fault}; disarmed; {text}'
        with self._diag_lock:
            try:
                self._diag.publish(level, text, values)
            except RuntimeError:
                if self.context.ok():
                    raise

    # ---- serial I/O thread ----------------------------------------------------
    def io_step(self) -> None:
        """Send what the schedule wants, read until its next event, publish valid telemetry."""
        core, lock, port = self._core, self._lock, self._transport
        with lock:
            frame = core.poll(time.monotonic())
            wake = core.next_wake()
        if frame:
            port.write(frame)
        data = port.read(min(max(0.0, wake - time.monotonic()), 0.05))
        if self.log_port_events(port) and not port.is_open:
            with lock:
                core.request_arm(False, time.monotonic())  # no line: disarmed at once
            self._publish_diagnostics()
        now = time.monotonic()
        with lock:
            telemetry = core.receive(data, now) if data else []
            events = core.update(now)
            for _ in telemetry:
                self._loop.tick(now)
        for tel in telemetry:
            msg = JointState(name=self._state_names, position=[*tel.position, tel.jaw])
            msg.header.stamp = self.get_clock().now().to_msg()
            self.publish(self._js_pub, msg)
            if tel.pressures is not None:
                pressures = Float64MultiArray(layout=PRESSURES_LAYOUT, data=list(tel.pressures))
                self.publish(self._pressures_pub, pressures)
        for event in events:
            self._log_event(event, now)
            self._publish_diagnostics()

    def _log_event(self, event: str, now: float) -> None:
        core = self._core
        if event == 'link lost':
            with self._lock:
                st = core.status(now)
            self.get_logger().error(
                f'{event}: disarmed (no valid telemetry for {st["since_valid_ms"]} ms, '
                f'timeouts {st["timeouts"]}, CRC errors {st["crc_errors"]})'
            )
        elif event == 'link degraded':
            self.get_logger().error(f'{event}: disarmed ({core.degraded})')
        else:
            self.get_logger().info(f'{event} ({"armed" if core.armed else "disarmed"})')

    def io_failed(self, exc: BaseException) -> None:
        """Disarm: the I/O thread failed (the process exits after close())."""
        with self._lock:
            self._core.request_arm(False, time.monotonic())

    def close(self) -> None:
        """Stop polling; tell the arm to hold (disarmed heartbeat); close the port."""
        self.stop_io()
        try:
            with self._lock:
                frame = self._codec.encode(
                    'heartbeat', {'arm_state': 'disarmed'}, 0, self._codec.spec.addresses['arm']
                )
            self._transport.write(frame)
            self._transport.close()
        except OSError:
            pass


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_serial_io_node(Rs485Driver, args)
