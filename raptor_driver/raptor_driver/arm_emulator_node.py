"""Node `arm_emulator`: the arm end of the RS-485 link, backed by the dynamics plant.

Answers every joint_command / joint_position_command / heartbeat on `port` with
joint_telemetry (encoder counts and the jaw opening); position commands drive the arm's hydraulic
position servo (raptor_dynamics/hydraulics.py, `hydraulics_file`); every command's jaw_rate drives
the jaw (raptor_dynamics.sim_core.Jaw, raptor.yaml `jaw`). Publishes what
it did, for hardware-in-the-loop checks: `~/sent_positions` (JointState: the six
positions and the jaw opening each telemetry frame encodes), `~/applied_effort` (Float64MultiArray:
each effort command it applied), `~/applied_setpoint` (JointState: each position
command handed to the servo), plus `/diagnostics`.
"""

from __future__ import annotations

import threading
import time

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from raptor_description.config import load_config
from raptor_description.ros.node import DiagnosticsPublisher, OK, Params, ParamSpec
from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore
from raptor_driver.frame_spec import frame_spec_problem, load_frame_spec
from raptor_driver.serial_io_node import run_serial_io_node, SerialIoNode
from raptor_driver.transport import SerialTransport
from raptor_dynamics.hydraulics import HydraulicPlant, hydraulics_file_problem, load_hydraulics
from raptor_dynamics.overlay import load_model, model_file_problem

#: The packaged arm (raptor.yaml): the defaults of the parameters below.
_ARM = load_config()

SPECS = [
    ParamSpec('port', '/dev/ttyUSB1', 'Serial device path or pyserial URL.', read_only=True),
    ParamSpec('baud', 115200, 'Line rate [bit/s].', min=300, max=12_000_000, read_only=True),
    ParamSpec('rs485', False, 'Kernel RS-485 mode on a real tty.', read_only=True),
    ParamSpec(
        'frame_spec',
        '',
        'Frame spec YAML; empty = packaged.',
        check=frame_spec_problem,
        read_only=True,
    ),
    ParamSpec(
        'hold_timeout',
        0.05,
        'No command for this long = hold (zero effort, brakes on) [s].',
        min=0.001,
        max=10.0,
        read_only=True,
    ),
    ParamSpec('integration_dt', 0.001, 'Plant step [s].', min=1e-5, max=0.01, read_only=True),
    ParamSpec(
        'initial_configuration',
        list(_ARM.initial_configuration),
        'Start positions [rad].',
        read_only=True,
    ),
    ParamSpec(
        'diagnostics_rate',
        2.0,
        'Periodic /diagnostics [Hz].',
        min=0.1,
        max=100.0,
        read_only=True,
    ),
    ParamSpec(
        'model_file',
        '',
        'The emulated arm: an identified overlay (raptor_identify) or a whole arm '
        "YAML; '' = raptor.yaml.",
        check=model_file_problem,
        read_only=True,
    ),
    ParamSpec(
        'hydraulics_file',
        '',
        "The arm's valves and position servo (position commands); '' = "
        'raptor_dynamics config/hydraulics.yaml.',
        check=hydraulics_file_problem,
        read_only=True,
    ),
]


class ArmEmulator(SerialIoNode):
    """Serial I/O thread around ArmEmulatorCore; ROS only reports."""

    def __init__(self) -> None:
        super().__init__('arm_emulator')
        cfg = load_config()
        self._names = [*cfg.joints.names, cfg.jaw.name]
        self.params = Params(
            self,
            SPECS,
        )
        p = self.params
        model = load_model(p.model_file, cfg)
        servo = HydraulicPlant(
            model, load_hydraulics(model.cfg, p.hydraulics_file or None), dt=p.integration_dt
        )
        servo.reset(p.initial_configuration)
        self._codec = FrameCodec(load_frame_spec(p.frame_spec or None))
        self._core = ArmEmulatorCore(
            self._codec, servo.plant, p.hold_timeout, t0=time.monotonic(), servo=servo
        )
        self._lock = threading.Lock()
        self._transport = SerialTransport(p.port, p.baud, rs485=p.rs485)
        self._pos_pub = self.create_publisher(JointState, '~/sent_positions', 1000)
        self._eff_pub = self.create_publisher(Float64MultiArray, '~/applied_effort', 1000)
        self._set_pub = self.create_publisher(JointState, '~/applied_setpoint', 1000)
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(1.0 / p.diagnostics_rate, self._publish_diagnostics)
        self.start_io()
        self.get_logger().info(f'arm emulator on {p.port} at {p.baud} baud (holding)')

    def io_step(self) -> None:
        """Read requests, answer them, report what was sent and applied."""
        data = self.read_port(self._transport, 0.01)
        with self._lock:
            replies = self._core.receive(data, time.monotonic())
        for r in replies:
            try:
                self._transport.write(r.data)
            except OSError as exc:
                self.get_logger().error(f'serial write: {exc}', throttle_duration_sec=1.0)
        for r in replies:
            js = JointState(name=self._names, position=[*r.position, r.jaw])
            js.header.stamp = self.get_clock().now().to_msg()
            self.publish(self._pos_pub, js)
            if r.effort is not None:
                self.publish(self._eff_pub, Float64MultiArray(data=list(r.effort)))
            if r.setpoint is not None:
                sp = JointState(name=self._names[:-1], position=list(r.setpoint))
                sp.header.stamp = js.header.stamp
                self.publish(self._set_pub, sp)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            c, d = self._core.counters, self._core.decoder.stats
            holding = self._core.holding
            jaw = self._core.jaw
            values = {
                'commands': c.commands,
                'position_commands': c.position_commands,
                'relief_hits': self._core.servo.valves.relief_hits,
                'heartbeats': c.heartbeats,
                'ignored': c.ignored,
                'holds': c.holds,
                'crc_errors': d.crc_errors,
                'header_errors': d.header_errors,
                'resyncs': d.resyncs,
                'bytes_discarded': d.bytes_discarded,
                'holding': holding,
                'jaw_opening_mm': round(jaw.opening * 1e3, 2),
                'jaw_speed_mm_s': round(jaw.speed * 1e3, 2),
            }
        self._diag.publish(OK, 'holding (brakes on)' if holding else 'moving', values)

    def close(self) -> None:
        """Stop the I/O thread and close the port."""
        self.stop_io()
        self._transport.close()


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_serial_io_node(ArmEmulator, args)
