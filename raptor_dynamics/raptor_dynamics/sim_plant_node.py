"""Node `sim_plant`: the simulated arm behind `effort_cmd` / `joint_states`.

The arm is raptor_dynamics.actuated_plant's, by `actuator`: the hydraulic arm (effort_cmd is
the torque demand to its torque servo; joint_states effort is the torque of the measured chamber
pressures, which go out on `hydraulic_pressures`), the linear valves, or an ideal torque source;
with `payload` [kg] at the tool.

- realtime: a timer at `publish_rate` runs the plant steps due by the monotonic
  clock (`integration_dt` each, so 1 kHz integration does not drift from wall
  time) and publishes `joint_states` stamped with the plant time on the ROS clock
  (start time + plant t). No valid command yet, or none for `watchdog_timeout` ->
  `stale_action` (brake: valves closed on the hydraulic arm, a hydraulic lock; brakes on, joints
  held, on the others; zero_effort: zero demand), WARN.
- lockstep: publishes `/clock`; re-publishes the t = 0 state every 0.1 s wall until
  the first command (once `lockstep_wait_for_subscribers` subscriptions are matched),
  then every valid command advances exactly `control_period`
  and publishes `/clock` and `joint_states` (stamp = new sim time); with
  `lockstep_max_speed` > 0 it waits before publishing, so that sim time runs at most that
  many times faster than wall time.

Commands of the wrong length, with NaN/Inf or beyond the arm's effort limits (raptor.yaml; the
rule of raptor_description.command_limits) are rejected, counted and never applied.
`valve_cmd` (Float64MultiArray, six raw valve commands in [-1, 1], the actuator
identification experiments; hydraulic arm only) drives the valves directly while it is fresh
(valve_input.py: refused and counted beyond +-1, NaN, wrong length, over message_caps' effort_cmd
size, or while effort_cmd drives the arm; effort_cmd is refused while valve_cmd does; stale after
`watchdog_timeout`: valves closed); in lock-step each valid valve_cmd advances `control_period` as
an effort_cmd does.
The jaw: `gripper_cmd` (std_msgs/Float64, -1 close .. +1 open) drives a first-order rate model
(raptor.yaml `jaw`) that stops at its limits; no valid gripper_cmd for `gripper_timeout` -> 0
(stop). NaN/Inf or a value outside [-1, 1] is rejected and counted.
joint_states carries the jaw's opening [m] and speed [m/s] as the seventh entry (effort 0: no
grip-force model).
A second publisher on effort_cmd or on valve_cmd (ros.writer_guard) is a one-writer fault: the
arm held (valves closed on the hydraulic arm, brakes on otherwise), neither applied any more,
ERROR on /diagnostics naming the writers, until the node restarts.
A second publisher on gripper_cmd likewise stops the jaw for good (no gripper_cmd applied).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

from builtin_interfaces.msg import Time
import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from raptor_description.command_limits import check_gripper, FIRST_COMMAND_LOG
from raptor_description.command_watchdog import CommandWatchdog
from raptor_description.loop_monitor import LoopMonitor
from raptor_description.message_caps import MAX_EFFORT_CMD_BYTES, size_problem
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    lean_publisher,
    lean_subscription,
    loop_rate_line,
    OK,
    Params,
    run_node,
    WARN,
    with_loop_status,
)
from raptor_description.ros.pressures_msg import PRESSURES_LAYOUT
from raptor_description.ros.stamps import from_s
from raptor_description.ros.writer_guard import WriterFault, WriterGuard
from raptor_description.settings import settings_of
from raptor_dynamics.actuated_plant import (
    build_plant,
    hold,
    hydraulic_status,
    measured_effort,
    PlantConfig,
)
from raptor_dynamics.disturbance import sine_disturbance
from raptor_dynamics.hydraulic_arm import HydraulicArm
from raptor_dynamics.overlay import resolve_model_file
from raptor_dynamics.sim_core import check_effort, Jaw, RealtimeSchedule
from raptor_dynamics.sim_plant_params import CFG, cross_check, SPECS
from raptor_dynamics.valve_input import ValveInput

LOCKSTEP_REPUBLISH_PERIOD = 0.1  # [s] wall, t = 0 state until the first command
DIAGNOSTICS_PERIOD = 0.5  # [s] wall


def _stamp(t: float) -> Time:
    sec, nanosec = from_s(t)
    return Time(sec=sec, nanosec=nanosec)


class SimPlant(Node):
    """The plant node; all dynamics live in FixedStepPlant."""

    def __init__(self) -> None:
        super().__init__('sim_plant')
        self.params = Params(self, SPECS, cross_check=cross_check, on_change=self._on_change)
        p = self.params
        cfg, overlay = resolve_model_file(p.model_file, CFG)
        if p.underwater:
            cfg = dataclasses.replace(cfg, water=dataclasses.replace(cfg.water, enabled=True))
        plant_config = PlantConfig(**{n: p[n] for n in settings_of(PlantConfig)})
        self.plant = build_plant(
            plant_config, cfg, overlay, payload=p.payload, disturbance=self._disturbance()
        )
        self.plant.reset(np.array(p.initial_configuration, dtype=float))
        self._hydraulic = isinstance(self.plant, HydraulicArm)
        self.names = [*cfg.joints.names, cfg.jaw.name]
        self.jaw = Jaw(
            cfg.jaw.position_lower,
            cfg.jaw.position_upper,
            cfg.jaw.velocity,
            cfg.jaw.time_constant,
            cfg.jaw.initial_opening,
        )
        self.gripper_watchdog = CommandWatchdog(p.gripper_timeout, size=1)
        self.lockstep = p.clock_mode == 'lockstep'
        self.watchdog = CommandWatchdog(p.watchdog_timeout)
        self.counts = {
            'commands_accepted': 0,
            'rejected_wrong_length': 0,
            'rejected_non_finite': 0,
            'rejected_beyond_limit': 0,
            'rejected_second_writer': 0,
            'joint_states_published': 0,
            'gripper_accepted': 0,
            'gripper_rejected_non_finite': 0,
            'gripper_rejected_out_of_range': 0,
            'rejected_valve_mode': 0,
        }
        self._effort_limit = np.array(cfg.joints.effort, dtype=float)
        self._rejected_since_report = 0
        self._gripper_rejected_since_report = 0
        self._js_pub = lean_publisher(self, JointState, 'joint_states', 10)
        if self._hydraulic:
            self._pressures_pub = lean_publisher(
                self, Float64MultiArray, 'hydraulic_pressures', 10
            )
        self._diag = DiagnosticsPublisher(self)
        lean_subscription(
            self, Float64MultiArray, 'effort_cmd', self._on_command_bytes, 10, raw=True
        )
        self._effort_guard = WriterGuard(self, 'effort_cmd', self._on_writer_fault)
        self.valves = ValveInput(p.watchdog_timeout, available=self._hydraulic)
        self._source = ''  # lock-step: 'effort' or 'valve', the first command's topic
        lean_subscription(self, Float64MultiArray, 'valve_cmd', self._on_valve_bytes, 10, raw=True)
        self._valve_guard = WriterGuard(self, 'valve_cmd', self._on_writer_fault)
        lean_subscription(self, Float64, 'gripper_cmd', self._on_gripper, 10)
        self._gripper_guard = WriterGuard(self, 'gripper_cmd', self._on_gripper_writer_fault)
        self._writer_guards = (self._effort_guard, self._valve_guard, self._gripper_guard)
        if self.lockstep:
            self._clock_pub = lean_publisher(self, Clock, '/clock', 10)
            self._republish = self.create_timer(LOCKSTEP_REPUBLISH_PERIOD, self._publish_initial)
            self._last_cmd_wall = time.monotonic()
            self._pace_origin: float | None = None  # [s] monotonic time of sim t = 0
            self._publish_initial()
        else:
            self._epoch = self.get_clock().now().nanoseconds * 1e-9
            self.schedule = RealtimeSchedule(p.integration_dt, time.monotonic())
            self.loop = LoopMonitor(p.publish_rate)
            self.create_timer(1.0 / p.publish_rate, self._tick)
            self._publish_state(self._epoch)
        self.create_timer(DIAGNOSTICS_PERIOD, self._report)
        self.get_logger().info(
            f'sim_plant: {p.clock_mode}, dt={p.integration_dt} s, '
            f'publish_rate={p.publish_rate} Hz, underwater={p.underwater}, actuator={p.actuator}, '
            f'payload={p.payload:g} kg' + (f', model {p.model_file}' if p.model_file else '')
        )
        self.get_logger().info(loop_rate_line(p.publish_rate, 'publish_rate'))

    def _disturbance(self):
        a = self.params.disturbance_amplitude
        return sine_disturbance(a, self.params.disturbance_frequency) if a != 0.0 else None

    def _on_change(self, names: set[str]) -> None:
        self.watchdog.timeout = self.params.watchdog_timeout
        self.valves.watchdog.timeout = self.params.watchdog_timeout
        self.gripper_watchdog.timeout = self.params.gripper_timeout
        self.plant.disturbance = self._disturbance()

    def _on_gripper(self, msg: Float64) -> None:
        if not self._gripper_guard.admit():
            self.counts['rejected_second_writer'] += 1
            return
        u, reason = check_gripper(msg.data)
        if u is None:
            self.counts[f'gripper_rejected_{reason}'] += 1
            self._gripper_rejected_since_report += 1
            self.get_logger().warning(
                f'gripper_cmd rejected ({reason}: expected -1..+1, got {msg.data})',
                throttle_duration_sec=1.0,
            )
            return
        self.counts['gripper_accepted'] += 1
        self.gripper_watchdog.accept(np.array([u]), time.monotonic())

    def _advance_jaw(self, dt: float) -> None:
        if self._gripper_guard.fault is not None:
            self.jaw.advance(0.0, dt)  # stopped for good
            return
        self.jaw.advance(float(self.gripper_watchdog.command(time.monotonic())[0]), dt)

    def _on_writer_fault(self, fault: WriterFault) -> None:
        """Put the brakes on for good: a second effort_cmd or valve_cmd writer."""
        self.get_logger().error(
            f'{self._held}: effort_cmd and valve_cmd are no longer applied (one-writer fault)'
        )
        self._report()

    def _on_gripper_writer_fault(self, fault: WriterFault) -> None:
        """Stop the jaw for good: a second gripper_cmd writer."""
        self.get_logger().error('jaw stopped: gripper_cmd is no longer applied (one-writer fault)')
        self._report()

    @property
    def _held(self) -> str:
        """How the arm is held: valves closed on the hydraulic arm, brakes on the others."""
        return 'valves closed' if self._hydraulic else 'brakes on'

    def _braked(self, now: float) -> bool:
        """Return whether the brakes are on (a one-writer fault, or stale with brake)."""
        if self._effort_guard.fault is not None or self._valve_guard.fault is not None:
            return True
        return (
            self.params.stale_action == 'brake'
            and self.watchdog.stale(now)
            and not self.valves.fresh(now)
        )

    def _admit_arm(self, guard: WriterGuard) -> bool:
        """Whether a command on guard's topic may move the arm (no one-writer fault on either)."""
        other = self._valve_guard if guard is self._effort_guard else self._effort_guard
        return guard.admit() and other.fault is None

    def _refuse_command(self, reason: str, data) -> None:
        """Count and log a refused effort_cmd (a long one by its length alone)."""
        self.counts[f'rejected_{reason}'] += 1
        self._rejected_since_report += 1
        detail = (
            f'{len(data)} values'
            if reason == 'wrong_length'
            else f'limits +-{self._effort_limit.tolist()} N m, got {list(data)}'
        )
        self.get_logger().warning(
            f'effort_cmd rejected ({reason}: {detail})', throttle_duration_sec=1.0
        )

    def _on_command_bytes(self, data: bytes) -> None:
        """Refuse an oversized effort_cmd unread (message_caps), else take it."""
        problem = size_problem(data, MAX_EFFORT_CMD_BYTES, 'effort_cmd')
        if problem:
            self.counts['rejected_wrong_length'] += 1
            self._rejected_since_report += 1
            self.get_logger().warning(problem, throttle_duration_sec=1.0)
            return
        self._on_command(deserialize_message(data, Float64MultiArray))

    def _on_command(self, msg: Float64MultiArray) -> None:
        if not self._admit_arm(self._effort_guard):
            self.counts['rejected_second_writer'] += 1
            return
        tau, reason = check_effort(msg.data, self._effort_limit)
        if tau is None:
            self._refuse_command(reason, msg.data)
            return
        now = time.monotonic()
        if (self._source == 'valve') if self.lockstep else self.valves.fresh(now):
            self.counts['rejected_valve_mode'] += 1
            self.get_logger().warning(
                'effort_cmd rejected: valve_cmd drives the arm', throttle_duration_sec=1.0
            )
            return
        self.counts['commands_accepted'] += 1
        if self.counts['commands_accepted'] == 1:
            self.get_logger().info(FIRST_COMMAND_LOG.format(topic='effort_cmd'))
        if self.lockstep:
            self._source = 'effort'
            self._lockstep_step(lambda dt: self.plant.advance(tau, dt))
        else:
            self.watchdog.accept(tau, now)

    def _on_valve_bytes(self, data: bytes) -> None:
        """Refuse an oversized valve_cmd unread (effort_cmd's cap), else take it."""
        problem = size_problem(data, MAX_EFFORT_CMD_BYTES, 'valve_cmd')
        if problem:
            self.valves.counts['valve_rejected_wrong_length'] += 1
            self._rejected_since_report += 1
            self.get_logger().warning(problem, throttle_duration_sec=1.0)
            return
        self._on_valve(deserialize_message(data, Float64MultiArray))

    def _on_valve(self, msg: Float64MultiArray) -> None:
        """Raw valve commands (valve_input.py): the actuator identification experiments."""
        if not self._admit_arm(self._valve_guard):
            self.counts['rejected_second_writer'] += 1
            return
        now = time.monotonic()
        effort = (self._source == 'effort') if self.lockstep else not self.watchdog.stale(now)
        u, reason = self.valves.accept(msg.data, now, effort)
        if u is None:
            self._rejected_since_report += 1
            self.get_logger().warning(
                f'valve_cmd rejected ({reason}: six values in [-1, 1] expected, while no '
                f'effort_cmd drives the arm; got {list(msg.data)[:8]})',
                throttle_duration_sec=1.0,
            )
            return
        if self.lockstep:
            self._source = 'valve'
            self._lockstep_step(lambda dt: self.plant.advance_valve(u, dt))

    def _lockstep_step(self, advance) -> None:
        """Lock-step: one control period of the plant under `advance(dt)`, then publish."""
        if self._republish is not None:
            self._republish.cancel()
            self.destroy_timer(self._republish)
            self._republish = None
        self._last_cmd_wall = time.monotonic()
        advance(self.params.control_period)
        self._advance_jaw(self.params.control_period)
        self._keep_pace()
        self._publish_clock()
        self._publish_state(self.plant.t)

    def _keep_pace(self) -> None:
        """Lock-step: sleep until sim time is at most `lockstep_max_speed` x wall time."""
        speed = self.params.lockstep_max_speed
        if speed <= 0.0:
            return
        if self._pace_origin is None:  # the first step: wall time starts here
            self._pace_origin = time.monotonic() - self.plant.t / speed
        wait = self._pace_origin + self.plant.t / speed - time.monotonic()
        if wait > 0.0:
            time.sleep(wait)

    def _tick(self) -> None:
        now = time.monotonic()
        n = self.schedule.due(now)
        if n == 0:
            return
        tau = self.watchdog.command(now)  # zeros when stale (trip counted)
        if self._braked(now):
            hold(self.plant, n * self.plant.dt)  # valves closed (hydraulic arm) or brakes on
        elif self.valves.fresh(now):
            self.plant.advance_valve(self.valves.watchdog.command(now), n * self.plant.dt)
        else:
            self.plant.advance(tau, n * self.plant.dt)
        self._advance_jaw(n * self.plant.dt)
        self._publish_state(self._epoch + self.schedule.shift + self.plant.t)
        self.loop.tick(now)

    def _publish_initial(self) -> None:
        if self._js_pub.get_subscription_count() < self.params.lockstep_wait_for_subscribers:
            return  # the run starts once everyone listening is matched
        self._publish_clock()
        self._publish_state(self.plant.t)

    def _publish_clock(self) -> None:
        self._clock_pub.publish(Clock(clock=_stamp(self.plant.t)))

    def _publish_state(self, stamp: float) -> None:
        msg = JointState(
            name=self.names,
            position=[*self.plant.q.tolist(), self.jaw.opening],
            velocity=[*self.plant.qd.tolist(), self.jaw.speed],
            effort=[*measured_effort(self.plant).tolist(), 0.0],
        )
        msg.header.stamp = _stamp(stamp)
        self._js_pub.publish(msg)
        self.counts['joint_states_published'] += 1
        if self._hydraulic and (
            self.counts['joint_states_published'] % self.params.pressures_every == 0
        ):
            self._pressures_pub.publish(
                Float64MultiArray(
                    layout=PRESSURES_LAYOUT, data=self.plant.pressures.ravel().tolist()
                )
            )

    def _report(self) -> None:
        values: dict[str, Any] = {
            'clock_mode': self.params.clock_mode,
            'plant_time': f'{self.plant.t:.6f}',
            'actuator': self.params.actuator,
            'payload_kg': f'{self.params.payload:g}',
            **hydraulic_status(self.plant),
            **self.counts,
            **self.valves.counts,
            'commands_rejected': self.counts['rejected_wrong_length']
            + self.counts['rejected_non_finite']
            + self.counts['rejected_beyond_limit'],
            'jaw_opening': f'{self.jaw.opening:.4f}',
            'gripper_stale': self.gripper_watchdog.stale(time.monotonic()),
        }
        problems = []
        if self._rejected_since_report:
            problems.append(
                f'{self._rejected_since_report} malformed or beyond-limit effort_cmd rejected'
            )
        if self._gripper_rejected_since_report:
            problems.append(
                f'{self._gripper_rejected_since_report} '
                'non-finite or out-of-range gripper_cmd rejected'
            )
        if self.lockstep:
            stalled = time.monotonic() - self._last_cmd_wall > self.params.watchdog_timeout
            values['stalled'] = stalled
            if stalled:
                problems.append(
                    'lock-step stalled: no effort_cmd'
                    if self.counts['commands_accepted']
                    else 'lock-step waiting for the first effort_cmd'
                )
        else:
            now = time.monotonic()
            stale = self.watchdog.stale(now)
            values.update(
                watchdog_stale=stale,
                watchdog_trips=self.watchdog.trips,
                dropped_steps=self.schedule.dropped,
            )
            if stale and not self.valves.fresh(now):  # (fresh valve_cmd drives the arm)
                action = (
                    self._held if self.params.stale_action == 'brake' else 'zero effort applied'
                )
                problems.append(
                    f'watchdog: no valid effort_cmd, {action}'
                    if self.watchdog.received_any()
                    else f'no effort_cmd yet, {action}'
                )
        level, text = WARN if problems else OK, '; '.join(problems) or 'running'
        actions = (self._held, self._held, 'jaw stopped')
        for guard, action in zip(self._writer_guards, actions):
            values.update(guard.values())
            fault = guard.problem()
            if fault:
                level, text = ERROR, f'{fault}; {action}; {text}'
        if not self.lockstep:
            level, text, values = with_loop_status(
                level, text, values, self.loop.status(time.monotonic())
            )
        # Rejections go out at once, and are counted towards the next status until one is
        # published.
        if self._diag.publish(
            level,
            text,
            values,
            force=bool(self._rejected_since_report or self._gripper_rejected_since_report),
        ):
            self._rejected_since_report = self._gripper_rejected_since_report = 0
        self._gripper_rejected_since_report = 0

    def close(self) -> None:
        """Log the final counts."""
        self.get_logger().info(f'sim_plant stopped at t={self.plant.t:.3f} s: {self.counts}')


def main(args: list[str] | None = None) -> None:
    """Entry point."""
    run_node(SimPlant, args)
