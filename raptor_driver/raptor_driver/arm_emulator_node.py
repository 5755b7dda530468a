"""Node `arm_emulator`: the arm end of the RS-485 link, backed by the dynamics plant.

Answers every joint_command / joint_position_command / heartbeat on `port` with
joint_telemetry (encoder counts and the jaw opening). The arm is sim_plant's
(raptor_dynamics.actuated_plant, `actuator`, `hydraulics_file`, `payload`, `model_file`): on the
hydraulic arm effort commands are the torque demand of its torque servo, position commands go to
its position servo and a hold closes its valves (emulator_core); every command's jaw_rate drives
the jaw (raptor_dynamics.sim_core.Jaw, raptor.yaml `jaw`). With `simulated_line` the node hosts
the link simulator (link_sim.LinkSimulator, the BPM line at `line_ber`) in its own process and
answers behind it: `port` is not opened, the topside end is a new pty, named in the log line
`topside end: PATH` (and linked at `topside_link`). Publishes what
it did, for hardware-in-the-loop checks: `~/sent_positions` (JointState: the six
positions and the jaw opening each telemetry frame encodes), `~/applied_effort` (Float64MultiArray:
each effort command it applied), `~/applied_setpoint` (JointState: each position
command handed to the servo), plus `/diagnostics`.
"""

from __future__ import annotations

from collections import deque
import threading
import time

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from raptor_description.config import load_config
from raptor_description.ros.node import DiagnosticsPublisher, OK, Params, ParamSpec
from raptor_driver.codec import FrameCodec
from raptor_driver.emulator_core import ArmEmulatorCore, Reply
from raptor_driver.frame_spec import load_frame_spec
from raptor_driver.link_sim import LinkSimulator, make_link
from raptor_driver.serial_io_node import run_serial_io_node, serial_specs, SerialIoNode
from raptor_driver.transport import ReopeningTransport
from raptor_dynamics.actuated_plant import build_plant, hydraulic_status, PlantConfig
from raptor_dynamics.arm_param_specs import arm_specs, INITIAL_CONFIGURATION, MODEL_FILE, PAYLOAD
from raptor_dynamics.hydraulic_arm import HydraulicArm
from raptor_dynamics.overlay import resolve_model_file
from raptor_dynamics.plant_factory import actuator_file_problem

#: [s] simulated_line: the arm is advanced to wall time this often between requests.
STEP_PERIOD = 0.002

SPECS = [
    *serial_specs('/dev/ttyUSB1', 'Serial device path or pyserial URL.'),
    ParamSpec(
        'hold_timeout',
        0.05,
        'No command for this long = hold (valves closed on the hydraulic arm, brakes on '
        'otherwise) [s].',
        min=0.001,
        max=0.5,
        read_only=True,
    ),
    *arm_specs(('integration_dt',)),
    INITIAL_CONFIGURATION,
    MODEL_FILE,
    *arm_specs(
        ('actuator', 'hydraulics_file'),
        actuator='hydraulic',
        actuator_description="The emulated arm's actuators, as sim_plant's: hydraulic (effort "
        'frames = the torque servo, position frames = the position servo), linear_valve (the '
        'static valve law and its position servo) or ideal (a torque source; position frames are '
        'ignored).',
    ),
    PAYLOAD,
    ParamSpec(
        'simulated_line',
        False,
        'Host the link simulator in this process and answer behind it (hil.sh): `port` is '
        "not opened; the topside end is a new pty, logged as 'topside end: PATH'.",
        read_only=True,
    ),
    ParamSpec(
        'line_ber',
        0.0,
        'simulated_line: half-bit symbol error probability on the line.',
        min=0.0,
        max=0.49,
        read_only=True,
    ),
    ParamSpec(
        'line_seed',
        -1,
        'simulated_line: seed of the bit errors; -1 = a fresh one each run.',
        min=-1,
        max=2**31 - 1,
        read_only=True,
    ),
    ParamSpec(
        'topside_link',
        '',
        "simulated_line: a symlink to create at this path for the topside end; '' = none.",
        read_only=True,
    ),
]


class ArmEmulator(SerialIoNode):
    """Serial I/O thread (or the in-process line's relay) around ArmEmulatorCore; ROS only reports.

    Replies are sent from the I/O side; what they did is published from the executor thread
    (a guard condition), off the path of the answer.
    """

    def __init__(self) -> None:
        super().__init__('arm_emulator')
        cfg = load_config()
        self._names = [*cfg.joints.names, cfg.jaw.name]
        self.params = Params(
            self,
            SPECS,
            cross_check=lambda v: actuator_file_problem(v['actuator'], v['hydraulics_file']),
        )
        p = self.params
        plant_config = PlantConfig(p.actuator, p.integration_dt, p.hydraulics_file)
        arm = build_plant(plant_config, *resolve_model_file(p.model_file, cfg), payload=p.payload)
        arm.reset(p.initial_configuration)
        self._codec = FrameCodec(load_frame_spec(p.frame_spec or None))
        self._core = ArmEmulatorCore(self._codec, arm, p.hold_timeout, t0=time.monotonic())
        self._lock = threading.Lock()
        self._pos_pub = self.create_publisher(JointState, '~/sent_positions', 1000)
        self._eff_pub = self.create_publisher(Float64MultiArray, '~/applied_effort', 1000)
        self._set_pub = self.create_publisher(JointState, '~/applied_setpoint', 1000)
        self._sent: deque[Reply] = deque()
        self._report_wake = self.create_guard_condition(self._publish_replies)
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(1.0 / p.diagnostics_rate, self._publish_diagnostics)
        self._transport: ReopeningTransport | None = None
        arm_text = f'{p.actuator} arm, payload {p.payload:g} kg'
        self._line: LinkSimulator | None = None
        if p.simulated_line:
            self.prefer_io_thread()  # the line's relay thread answers
            self._line = LinkSimulator(
                baud=p.baud,
                ber=p.line_ber,
                seed=None if p.line_seed < 0 else p.line_seed,
                device=self._answer,
            ).start()
            make_link(self._line.port_a, p.topside_link or None)
            self._stepper = self.start_thread(self._step_run, 'arm_steps', 'arm stepping thread')
            self.get_logger().info(
                f'arm emulator ({arm_text}) at {p.baud} baud behind a simulated line '
                f'(BER {p.line_ber:g}), holding; topside end: {self._line.port_a}'
            )
        else:
            self._transport = self.open_port()
            self.start_io()
            self.get_logger().info(
                f'arm emulator ({arm_text}) on {p.port} at {p.baud} baud (holding)'
            )

    def _step_run(self) -> None:
        """Keep the arm at wall time between requests (simulated_line).

        A request then finds at most STEP_PERIOD of plant steps to take before its answer, not a
        whole poll cycle's, which on the hydraulic arm take a good part of the driver's response
        window (raptor_driver/README.md, arm_emulator).
        """
        while not self._stop.wait(STEP_PERIOD):
            with self._lock:
                self._core.update(time.monotonic())

    def _answer(self, data: bytes, now: float) -> bytes:
        """Answer the requests in `data`, received at `now`; return the bytes to send."""
        with self._lock:
            replies = self._core.receive(data, now)
        if replies:
            self._sent.extend(replies)
            try:
                self._report_wake.trigger()
            except Exception:
                if self.context.ok():  # else: SIGINT shut the context down, the exit asked for
                    raise
        return b''.join(r.data for r in replies)

    def io_step(self) -> None:
        """Read requests from the port and answer them."""
        data = self.read_port(self._transport, 0.01)
        reply = self._answer(data, time.monotonic())
        if reply:
            self._transport.write(reply)
            self.log_port_events(self._transport)

    def _publish_replies(self) -> None:
        """Report what the replies sent so far encoded and applied."""
        stamp = self.get_clock().now().to_msg()
        while self._sent:
            r = self._sent.popleft()
            js = JointState(name=self._names, position=[*r.position, r.jaw])
            js.header.stamp = stamp
            self._pos_pub.publish(js)
            if r.effort is not None:
                self._eff_pub.publish(Float64MultiArray(data=list(r.effort)))
            if r.setpoint is not None:
                sp = JointState(name=self._names[:-1], position=list(r.setpoint))
                sp.header.stamp = stamp
                self._set_pub.publish(sp)

    def _publish_diagnostics(self) -> None:
        if self._line is not None and not self._line.is_alive():
            raise RuntimeError(f'the simulated line stopped: {self._line.error!r}')
        with self._lock:
            self._core.update(time.monotonic())  # hold once commands stop, also with no request
            c, d = self._core.counters, self._core.decoder.stats
            holding = self._core.holding
            jaw = self._core.jaw
            values = {
                'commands': c.commands,
                'position_commands': c.position_commands,
                'actuator': self.params.actuator,
                'payload_kg': f'{self.params.payload:g}',
                **hydraulic_status(self._core.plant),
                'heartbeats': c.heartbeats,
                'ignored': c.ignored,
                'refused': c.refused,
                'last_refusal': self._core.last_refusal,
                'holds': c.holds,
                'crc_errors': d.crc_errors,
                'header_errors': d.header_errors,
                'resyncs': d.resyncs,
                'bytes_discarded': d.bytes_discarded,
                'holding': holding,
                'jaw_opening_mm': round(jaw.opening * 1e3, 2),
                'jaw_speed_mm_s': round(jaw.speed * 1e3, 2),
            }
        if self._line is not None:
            for direction, st in self._line.stats.items():
                values[f'line_{direction}_symbol_flips'] = st.line.symbol_flips
                values[f'line_{direction}_framing_errors'] = st.line.framing_errors
                values[f'line_{direction}_bytes_delivered'] = st.bytes_delivered
        held = 'valves closed' if isinstance(self._core.plant, HydraulicArm) else 'brakes on'
        self._diag.publish(OK, f'holding ({held})' if holding else 'moving', values)

    def io_failed(self, exc: BaseException) -> None:
        """Go silent: the line is cut, so the driver's reply watchdog disarms (the process exits).

        An arm whose simulation failed answers nothing rather than positions that no longer move.
        """
        if self._line is not None:
            self._line.cut()

    def close(self) -> None:
        """Stop the I/O thread and close the port (or stop the line and remove its link)."""
        if self._line is not None:
            self._stop.set()
            self._stepper.join(timeout=2.0)
            self._line.stop()
            make_link(None, self.params.topside_link or None)
            return
        self.stop_io()
        self._transport.close()


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_serial_io_node(ArmEmulator, args)
