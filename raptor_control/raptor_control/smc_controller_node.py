"""Node `smc_controller`: joint_states + joint_setpoint -> effort_cmd, once per new joint state.

Subscribes `joint_states` (sensor_msgs/JointState) and `joint_setpoint`
(trajectory_msgs/JointTrajectory); publishes `effort_cmd` (std_msgs/Float64MultiArray,
N m in joint order), `~/sliding_variable` (Float64MultiArray, z [rad/s], with every
`sliding_variable_every`-th command) and
`/diagnostics`. The loop (stamps, observer, law, revised commands) is
`raptor_control.controller_core`; this node converts messages and watches inputs:

- malformed joint states (names, lengths, NaN/Inf) or none for `state_timeout`
  (steady clock, checked every 10 ms) -> no commands and ERROR on /diagnostics
  until valid states arrive again (observer re-seeded then);
- setpoints follow the rules of `raptor_control.setpoint` (stale -> hold the
  position measured at that moment, re-latched when the arm is found more than
  `hold_recapture` away from it); a stamp answered while `effort_cmd` has no
  subscriber is not yet a duplicate (a lock-step plant re-sends its first state
  until a command arrives);
- a second publisher on joint_setpoint (its one writer is trajectory_controller;
  ros.writer_guard) holds the measured position for good, setpoints no longer applied,
  ERROR on /diagnostics naming the writers.
"""

from __future__ import annotations

import time
from typing import Any, Mapping

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from raptor_control.controller_core import ControllerCore, RESYNC_STATES
from raptor_control.law_factory import law_from, LawConfig
from raptor_control.observers import make_observer, ObserverConfig, VelocityObserver
from raptor_control.setpoint import SetpointTracker
from raptor_description.command_limits import capped_by
from raptor_description.config import load_config
from raptor_description.joint_order import joint_state_vectors
from raptor_description.loop_monitor import LoopMonitor
from raptor_description.message_caps import MAX_TRAJECTORY_BYTES, size_problem, trajectory_problem
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    lean_publisher,
    lean_subscription,
    loop_rate_line,
    OK,
    Params,
    ParamSpec,
    run_node,
    stop_requested,
    WARN,
    with_loop_status,
)
from raptor_description.ros.params import setting_specs
from raptor_description.ros.stamps import to_ns, to_s
from raptor_description.ros.writer_guard import WriterFault, WriterGuard
from raptor_description.settings import settings_of
from raptor_dynamics.model import MAX_PAYLOAD, RaptorModel, scaled_mass_config
from raptor_dynamics.overlay import model_file_problem, resolve_model_file

_CFG = load_config()
NAMES = tuple(_CFG.joints.names)
WATCHDOG_PERIOD = 0.01  # [s] steady clock
#: The law's parameters, LawConfig's fields (default, range, description written there).
LAW_SETTINGS = tuple(settings_of(LawConfig))
#: The loop rate and delay: graph-wide (config/graph.yaml), set at start only.
GRAPH_SETTINGS = ('control_period', 'loop_delay')
#: The parameters of the law and of the observer: they change the loop's stability, and are
#: refused while the controller commands the arm.
LAW_PARAMETERS = frozenset({*LAW_SETTINGS, 'effort_limit'})
#: The observer's parameters, ObserverConfig's fields.
OBSERVER_SETTINGS = tuple(settings_of(ObserverConfig))
OBSERVER_PARAMETERS = frozenset(OBSERVER_SETTINGS)
#: Refused while commanding: the law's, the observer's, and the rejoin ramp's speed.
LOOP_PARAMETERS = LAW_PARAMETERS | OBSERVER_PARAMETERS | {'rejoin_speed'}
#: The controller counts as commanding the arm until this long after its last command [s].
COMMAND_HOLDOFF = 1.0
DIAGNOSTICS_EVERY = 50  # watchdog ticks between periodic /diagnostics (0.5 s)


SPECS = [
    *setting_specs(LawConfig(), LAW_SETTINGS, read_only=GRAPH_SETTINGS),
    ParamSpec(
        'effort_limit',
        list(_CFG.joints.effort),
        "Torque limit per joint [N m], at most the arm's own (raptor.yaml).",
        check=capped_by('effort_limit', _CFG.joints.effort, 'N m'),
    ),
    ParamSpec(
        'model_mass_factor',
        1.0,
        "Controller model's link masses times this (robustness runs).",
        min=0.1,
        max=10.0,
        read_only=True,
    ),
    ParamSpec(
        'payload',
        0.0,
        "The payload the controller's model carries at the tool [kg] (sim.sh --payload tells it "
        "the arm's); 0 .. 230.",
        min=0.0,
        max=MAX_PAYLOAD,
        read_only=True,
    ),
    ParamSpec(
        'setpoint_acceleration_limit',
        100.0,
        'A setpoint point with a larger |acceleration| is refused '
        '[rad/s^2] (positions and velocities: the arm limits).',
        min=1.0,
        max=1e4,
    ),
    ParamSpec(
        'model_file',
        '',
        'Controller model: an identified overlay (raptor_identify) or a whole arm YAML; '
        "'' = raptor.yaml. model_mass_factor scales the masses of raptor.yaml's boxes, "
        'not of an overlay.',
        check=model_file_problem,
        read_only=True,
    ),
    ParamSpec(
        'setpoint_timeout',
        0.5,
        'A setpoint is stale this long after it ends [s].',
        min=1e-3,
        max=0.5,
    ),
    ParamSpec(
        'hold_recapture',
        0.05,
        'Holding and the arm this far off the held pose -> hold here [rad].',
        min=1e-3,
        max=6.3,
    ),
    ParamSpec(
        'rejoin_speed',
        0.02,
        'After a gap in the joint_states (a stalled loop, the arm braked meanwhile) the desired '
        'position ramps from the measured one to the setpoint at its speed plus this [rad/s].',
        min=1e-3,
        max=0.1,
    ),
    ParamSpec(
        'state_timeout',
        0.05,
        'No joint_states for this long -> stop commanding, ERROR [s].',
        min=0.02,
        max=0.5,
    ),
    *setting_specs(ObserverConfig(), OBSERVER_SETTINGS),
    ParamSpec(
        'revise_acceleration',
        2.0,
        "A setpoint whose acceleration differs from the last command's by "
        'more than this is answered at once, for the last joint state [rad/s^2]; '
        '0 = at the next state. '
        'Off on simulated time (a lock-step plant steps on every command).',
        min=0.0,
        max=1e4,
    ),
    ParamSpec(
        'sliding_variable_every',
        10,
        'Publish ~/sliding_variable with every N-th command (each message costs the loop CPU).',
        min=1,
        max=100000,
    ),
]


def _controller_model(
    mass_factor: float, model_file: str = '', payload: float = 0.0
) -> RaptorModel:
    cfg, overlay = resolve_model_file(model_file, _CFG)
    return RaptorModel.from_config(scaled_mass_config(cfg, mass_factor), overlay, payload=payload)


def _build_law(model: RaptorModel, v: Mapping[str, Any]):
    config = LawConfig(**{n: v[n] for n in LAW_SETTINGS})
    return law_from(config, model, np.array(v['effort_limit'], dtype=float))


def _build_observer(v: Mapping[str, Any]) -> VelocityObserver:
    return make_observer(ObserverConfig(**{n: v[n] for n in OBSERVER_SETTINGS}))


class SmcController(Node):
    """The controller node: message conversion and input watchdogs around the pure law."""

    def __init__(self) -> None:
        super().__init__('smc_controller')
        self._last_receipt: float | None = None
        self.params = Params(
            self,
            SPECS,
            cross_check=self._cross_check,
            on_change=self._on_change,
            refuse_now=self._refuse_while_commanding,
        )
        v = self.params.as_dict()
        factor = v['model_mass_factor']
        self.model = _controller_model(factor, v['model_file'], v['payload'])
        self.setpoints = SetpointTracker(
            NAMES,
            self.model.lower,
            self.model.upper,
            self.model.velocity_limit,
            v['setpoint_acceleration_limit'],
            v['setpoint_timeout'],
            v['hold_recapture'],
            v['rejoin_speed'],
        )
        # On simulated time (lock-step) the wall-clock rate says nothing about the loop, and every
        # command steps the plant: no revised commands.
        self._realtime = not self.get_parameter('use_sim_time').value
        self.core = ControllerCore(
            _build_law(self.model, v),
            _build_observer(v),
            self.setpoints,
            v['control_period'],
            v['revise_acceleration'] if self._realtime else 0.0,
        )
        self.counts = {
            'commands': 0,
            'revised_commands': 0,
            'malformed_states': 0,
            'rejected_setpoints': 0,
            'stale_events': 0,
            'saturated_commands': 0,
            'rejected_second_writer': 0,
        }
        self.fault = ''
        self._mode = self.setpoints.mode
        self._ticks = 0
        self.loop = LoopMonitor(1.0 / v['control_period'])
        self._cmd_pub = lean_publisher(self, Float64MultiArray, 'effort_cmd', 10)
        self._z_pub = lean_publisher(self, Float64MultiArray, '~/sliding_variable', 10)
        self._diag = DiagnosticsPublisher(self)
        # Depth 1: a controller that fell behind answers the newest state, never a backlog of old
        # ones.
        lean_subscription(self, JointState, 'joint_states', self._on_state, 1)
        lean_subscription(
            self, JointTrajectory, 'joint_setpoint', self._on_setpoint_bytes, 10, raw=True
        )
        self._setpoint_guard = WriterGuard(self, 'joint_setpoint', self._on_writer_fault)
        self.create_timer(
            WATCHDOG_PERIOD, self._watchdog, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(
            f'smc_controller: law={v["law"]}, control_period={v["control_period"]} s, '
            f'model mass factor {factor}'
        )
        self.get_logger().info(loop_rate_line(1.0 / v['control_period'], 'control_period'))

    def _cross_check(self, v: Mapping[str, Any]) -> str | None:
        model = getattr(self, 'model', None) or _controller_model(
            v['model_mass_factor'], v['model_file'], v['payload']
        )
        try:
            _build_law(model, v)
            _build_observer(v)
        except ValueError as exc:
            return str(exc)
        return None

    def _commanding(self) -> bool:
        """Whether the controller is commanding the arm (a command within COMMAND_HOLDOFF)."""
        return (
            self._last_receipt is not None
            and time.monotonic() - self._last_receipt <= COMMAND_HOLDOFF
        )

    def _refuse_while_commanding(self, names: set[str]) -> str | None:
        loop = sorted(names & LOOP_PARAMETERS)
        if loop and self._commanding():
            return (
                f'{", ".join(loop)}: read-only while smc_controller commands the arm (they change '
                "the loop's stability); stop the joint_states first"
            )
        return None

    def _on_change(self, names: set[str]) -> None:
        v = self.params.as_dict()
        if names & LAW_PARAMETERS:
            self.core.law = _build_law(self.model, v)
        if names & OBSERVER_PARAMETERS:
            self.core.observer = _build_observer(v)
            self.core.reset_observer()
        if self._realtime:
            self.core.revise_acceleration = v['revise_acceleration']
        self.setpoints.timeout = v['setpoint_timeout']
        self.setpoints.acceleration_limit = v['setpoint_acceleration_limit']
        self.setpoints.recapture = v['hold_recapture']
        self.setpoints.rejoin_speed = v['rejoin_speed']
        self.get_logger().info(f'parameters changed: {sorted(names)}')

    def _set_fault(self, fault: str) -> None:
        """Publish a new fault, or its end, at once (also within the diagnostics' rate limit)."""
        if fault and fault != self.fault:
            self.get_logger().error(fault)
            self.fault = fault
            self.core.reset_observer()
            self._report(force=True)
        elif not fault and self.fault:
            self.get_logger().info(f'joint_states valid again after: {self.fault}')
            self.fault = ''
            self._report(force=True)

    def _on_state(self, msg: JointState) -> None:
        try:
            q, qd = joint_state_vectors(NAMES, msg)
        except ValueError as exc:
            self.counts['malformed_states'] += 1
            self._set_fault(f'malformed joint_states: {exc}')
            return
        stamp_ns = to_ns(msg.header.stamp)
        resyncs = self.core.counts['stamp_resyncs']
        tau = self.core.on_state(stamp_ns, q, qd, self._now())
        if self.core.counts['stamp_resyncs'] != resyncs:
            self._log_resync()
        if tau is None:
            return
        self._last_receipt = time.monotonic()
        if self._send(tau):
            if self._cmd_pub.get_subscription_count() > 0:
                self.core.answered(stamp_ns)
            self.counts['commands'] += 1
            self.loop.tick(self._last_receipt)
            if self.counts['commands'] % self.params.sliding_variable_every == 0:
                self._z_pub.publish(Float64MultiArray(data=self.core.law.last.z.tolist()))
        if self.setpoints.mode != self._mode:
            self._mode = self.setpoints.mode
            self._report(force=True)

    def _log_resync(self) -> None:
        newest, followed = self.core.resync
        self.get_logger().warning(
            f'joint_states out of order: {RESYNC_STATES} stamps in a row older than the newest '
            f'({newest * 1e-9:.3f} s); following them from {followed * 1e-9:.3f} s (the newest '
            'was from the future, or the clock stepped back)'
        )

    def _on_setpoint_bytes(self, data: bytes) -> None:
        """Cap the setpoint's size and counts (message_caps) before any point is read."""
        reason = size_problem(data, MAX_TRAJECTORY_BYTES, 'joint_setpoint')
        msg = None if reason else deserialize_message(data, JointTrajectory)
        reason = reason or trajectory_problem(msg)
        if reason:
            self._refuse_setpoint(reason)
            return
        self._on_setpoint(msg)

    def _refuse_setpoint(self, reason: str) -> None:
        self.counts['rejected_setpoints'] += 1
        self.get_logger().warning(f'joint_setpoint rejected: {reason}', throttle_duration_sec=1.0)

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        if not self._setpoint_guard.admit():
            self.counts['rejected_second_writer'] += 1
            return  # a second writer: holding
        now = self._now()
        reason = self.setpoints.accept(msg.joint_names, msg.points, to_s(msg.header.stamp), now)
        if reason:
            self._refuse_setpoint(reason)
            return
        if not self.fault:
            tau = self.core.on_setpoint(now)
            if tau is not None and self._send(tau):
                self.counts['revised_commands'] += 1

    def _on_writer_fault(self, fault: WriterFault) -> None:
        """Hold the measured position for good: a second joint_setpoint writer."""
        self.setpoints.drop()
        self.get_logger().error('holding: joint_setpoint is no longer applied (one-writer fault)')
        self._report(force=True)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _send(self, tau: np.ndarray) -> bool:
        """Publish a torque [N m]; a non-finite one is a fault, never sent. Whether it was sent."""
        if not np.all(np.isfinite(tau)):
            self._set_fault('control law produced a non-finite torque')
            return False
        self._set_fault('')
        self._cmd_pub.publish(Float64MultiArray(data=tau.tolist()))
        self.counts['saturated_commands'] += int(self.core.law.last.saturated.any())
        return True

    def _watchdog(self) -> None:
        if stop_requested():  # the graph stops around this node: no stale-state fault
            return
        if (
            self._last_receipt is not None
            and time.monotonic() - self._last_receipt > self.params.state_timeout
            and not self.fault
        ):
            self.counts['stale_events'] += 1
            timeout = self.params.state_timeout
            self._set_fault(
                f'joint_states out of order: the last {self.core.behind} older than the newest '
                'stamp, commands stopped'
                if self.core.behind
                else f'stale joint_states: none for {timeout} s, commands stopped'
            )
        self._ticks += 1
        if self._ticks % DIAGNOSTICS_EVERY == 0:
            self._report()

    def _report(self, force: bool = False) -> None:
        """/diagnostics: throttled, or at once when `force` (a change of mode)."""
        info = self.core.law.last
        values: dict[str, Any] = {
            'law': self.params.law,
            'mode': self.setpoints.mode,
            'fault': self.fault or 'none',
            **self.core.counts,
            **self.counts,
            'observer_jumps': self.core.observer.jumps,
            'hold_recaptures': self.setpoints.recaptures,
            'rejoins': self.setpoints.rejoins,
        }
        if info is not None:
            values.update(
                z=np.round(info.z, 6).tolist(),
                error=np.round(info.e, 6).tolist(),
                saturated=info.saturated.astype(int).tolist(),
                sigma=info.sigma,
            )
        values.update(self._setpoint_guard.values())
        if self._setpoint_guard.fault:
            level, text = ERROR, f'{self._setpoint_guard.problem()}; holding'
        elif self.fault:
            level, text = ERROR, self.fault
        elif self._last_receipt is None:
            level, text = WARN, 'waiting for joint_states'
        elif info is not None and info.saturated.any():
            level, text = (
                WARN,
                f'torque saturated on joints {np.nonzero(info.saturated)[0].tolist()}',
            )
        else:
            level, text = OK, f'tracking ({self.setpoints.mode})'
        if self._last_receipt is not None and self._realtime:
            level, text, values = with_loop_status(
                level, text, values, self.loop.status(time.monotonic())
            )
        self._diag.publish(level, text, values, force=force)


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(SmcController, args)
