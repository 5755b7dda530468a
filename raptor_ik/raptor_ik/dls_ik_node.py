"""dls_ik: commanded twists -> joint setpoints at a fixed rate (thin rclpy shell around `IKLoop`).

Sub `twist_cmd` (geometry_msgs/TwistStamped in any frame the tree joins to raptor_base: the arm's
own, dls_ik's camera (`camera_frame`, `camera_pose`, latched on /tf_static), the mount's parent and
whatever other nodes publish on /tf and /tf_static, at the message's stamp; empty frame_id ->
`default_frame`; stale or future stamps refused: `twist_frames`, `twist_input`, `dls_ik_frames`),
`joint_jog` (control_msgs/JointJog), `joint_states` (older than `state_timeout` the IK holds and
resyncs on the next fresh one: `measured_state`), `vehicle_odometry` (nav_msgs/Odometry; with
`stabilise` the tool is held still in the world: `stabiliser`), `arm_owner` (std_msgs/UInt8,
latched, for the status). Pub `teleop/joint_setpoint` (trajectory_msgs/JointTrajectory, one
point; trajectory_controller passes it on to `joint_setpoint` while the pilot owns the arm) every
1/`rate` s while the pilot commands (or `stabilise` is on) and until the arm has ramped down after
it; idle, nothing. Keep-out volumes latched on `keep_out_markers`, the closest pair on
`keep_out_clearance`, `/diagnostics`, service `~/resync`. The topics and rules are in raptor_ik's
README.
"""

from __future__ import annotations

import math
import time
from typing import Callable

from builtin_interfaces.msg import Duration
from control_msgs.msg import JointJog
from geometry_msgs.msg import TwistStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from raptor_description.arm_owner import owner_name, OWNER_TOPIC
from raptor_description.joint_order import joint_vector
from raptor_description.loop_monitor import LoopMonitor
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    LATCHED_QOS,
    lean_publisher,
    lean_subscription,
    level_value,
    loop_rate_line,
    loop_rate_spec,
    OK,
    Params,
    ParamSpec,
    run_node,
    WARN,
    with_loop_status,
)
from raptor_description.ros.stamps import from_ns
from raptor_description.ros.vectors import six
from raptor_description.urdf_gen import BASE_FRAME, TWIST_FRAMES
from raptor_dynamics.model import RaptorModel
from raptor_ik.dls_ik_params import config_from, CONFIG_SPECS, INPUT_SPECS, STABILISE_SPECS
from raptor_ik.ik_loop import FOLLOW_RESYNC_AFTER, IKLoop
from raptor_ik.joint_jog import jog_rates
from raptor_ik.keep_out import KEEP_OUT_FILE_SPEC, KeepOut, KeepOutError, load_keep_out
from raptor_ik.keep_out_msgs import volume_markers
from raptor_ik.measured_state import MeasuredState, RESYNC, STALE
from raptor_ik.rate_ik import RateIK
from raptor_ik.ros.clearance_publisher import ClearancePublisher
from raptor_ik.ros.dls_ik_frames import FrameInputs
from raptor_ik.solvers import Reason
from raptor_ik.twist_frames import camera_problem
from raptor_ik.twist_input import TwistRefused

_NEAR_SINGULAR = (
    Reason.NEAR_SINGULAR,
    Reason.SINGULAR,
    Reason.DAMPED,
    Reason.SINGULARITY_SCALED,
    Reason.SINGULARITY_STOP,
)


#: Period of the loop-timing evaluation (and so of the periodic /diagnostics) [s].
LOOP_STATUS_PERIOD = 0.5
#: Every joint slower than this [rad/s]: the arm has ramped down to rest.
REST_SPEED = 1e-6
#: A new command resyncs the IK to joint_states when they differ by more than this [rad].
CLAIM_RESYNC = 1e-3

_NODE_SPECS = (
    loop_rate_spec('rate', 'Setpoint rate [Hz].'),
    ParamSpec('twist_timeout', 0.1, 'A twist older than this is stale [s].', min=0.001, max=0.5),
    ParamSpec(
        'max_linear_speed',
        2.0,
        'A twist faster than this is refused [m/s] (the arm cannot follow: '
        'about its joint speed limits times its reach).',
        min=0.01,
        max=10.0,
    ),
    ParamSpec(
        'max_angular_speed',
        4.0,
        'A twist turning faster than this is refused [rad/s].',
        min=0.01,
        max=20.0,
    ),
    ParamSpec(
        'default_frame',
        BASE_FRAME,
        'Frame of twists with an empty header.frame_id.',
        choices=TWIST_FRAMES,
    ),
    ParamSpec(
        'revise_twist',
        0.02,
        'A twist that changes the command by more than this on a component '
        "[m/s, rad/s] is applied at once: the current period's setpoint is recomputed and "
        'sent again; '
        '0 = at the next tick.',
        min=0.0,
        max=100.0,
    ),
    ParamSpec(
        'resync_threshold',
        0.2,
        'Resync to joint_states when |measured - commanded| '
        'exceeds this on a joint [rad]; 0 = never.',
        min=0.0,
        max=10.0,
    ),
    ParamSpec(
        'follow_error',
        0.1,
        'The setpoint leads the measured joints by at most this on a joint [rad]: beyond it '
        'the arm is not following (a stalled controller, a braked arm) and nothing is '
        'integrated until it is back within (resynced to joint_states after 0.5 s); below '
        'resync_threshold; 0 = no bound.',
        min=0.0,
        max=10.0,
    ),
    KEEP_OUT_FILE_SPEC,
    ParamSpec(
        'camera_frame',
        'camera',
        "Name of the camera's frame, a third frame for twist_cmd.",
        read_only=True,
    ),
    ParamSpec(
        'camera_pose',
        [0.45, -0.55, -0.2, 0.0, 0.5235987755982988, 0.0],
        'The camera in raptor_base: x, y, z [m], roll, pitch, yaw [rad] (URDF rpy; x along the '
        'view, z up). Default: the camera housing of '
        'keep_out.yaml, looking forward and 30 deg down.',
        read_only=True,
    ),
)

SPECS = CONFIG_SPECS + _NODE_SPECS + INPUT_SPECS + STABILISE_SPECS


def cross_check(values) -> str | None:
    """Reason a parameter set is refused as a whole, or None."""
    try:
        config_from(values).validate()
    except ValueError as exc:
        return str(exc)
    for gain in ('position_gain', 'orientation_gain'):
        if values[gain] > values['rate']:
            return (
                f'{gain} {values[gain]} / rate {values["rate"]} '
                'must be <= 1 (discrete loop stability)'
            )
    if 0.0 < values['resync_threshold'] <= values['follow_error']:
        return (
            f'follow_error {values["follow_error"]} must be below resync_threshold '
            f'{values["resync_threshold"]} (the resync would come first)'
        )
    if values['state_timeout'] * values['rate'] < 2.0:
        return f'state_timeout {values["state_timeout"]} s must span at least 2 periods of rate'
    if values['stabilise_gain'] * 2.0 > values['rate']:
        return f'stabilise_gain {values["stabilise_gain"]} must be below rate / 2'
    return camera_problem(values['camera_frame'], list(values['camera_pose']))


class DlsIkNode(Node):
    """The ROS shell: parameters, message conversion, staleness, resync, diagnostics."""

    def __init__(self) -> None:
        super().__init__('dls_ik')
        self.params = Params(self, SPECS, cross_check=cross_check, on_change=self._on_params)
        self.model = RaptorModel.default()
        self.joint_names = list(self.model.joint_names)
        p = self.params
        self.ik_loop = IKLoop(
            None, p.rate, p.twist_timeout, p.resync_threshold, p.revise_twist, p.follow_error
        )
        self.measured = MeasuredState(p.state_timeout)
        self.counts = dict.fromkeys(
            (
                'cycles',
                'setpoints',
                'twists',
                'twists_rejected_nonfinite',
                'twists_rejected_frame',
                'twists_rejected_speed',
                'twists_rejected_stale',
                'twists_rejected_future',
                'twists_rejected_transform',
                'joint_states',
                'joint_states_rejected',
                'resyncs_requested',
                'stale_cycles',
                'singularity_cycles',
                'joint_limit_cycles',
                'keep_out_cycles',
                'idle_cycles',
                'claims',
                'jogs',
                'jogs_rejected',
            ),
            0,
        )
        self.owner = 'none'
        self.publishing = False  # the pilot commands, or the arm ramps down after a command
        self._idle_check = -math.inf  # when the idle arm was last checked against keep-out [s]
        self._idle_overlap = None
        self._resyncs_logged = 0
        self._refusals_logged: dict[str, float] = {}
        try:
            volumes = load_keep_out(self.params.keep_out_file or None)
            self.keep_out = KeepOut(self.model, volumes)
        except KeepOutError as exc:
            self.get_logger().fatal(f'keep_out_file: {exc}')
            raise
        self.diag = DiagnosticsPublisher(self)
        self.create_publisher(MarkerArray, 'keep_out_markers', LATCHED_QOS).publish(
            volume_markers(volumes)
        )
        self.clearance = ClearancePublisher(self)
        self.frames = FrameInputs(self, self.model, p)
        self.pub = lean_publisher(self, JointTrajectory, 'teleop/joint_setpoint', 10)
        self.twist_sub = lean_subscription(self, TwistStamped, 'twist_cmd', self._on_twist, 10)
        lean_subscription(self, JointState, 'joint_states', self._on_joint_states, 10)
        lean_subscription(self, JointJog, 'joint_jog', self._on_jog, 10)
        self.create_service(Trigger, '~/resync', self._on_resync)
        self.create_subscription(UInt8, OWNER_TOPIC, self._on_owner, LATCHED_QOS)
        self.timer = self.create_timer(1.0 / self.params.rate, self._tick)
        self.loop = LoopMonitor(self.params.rate)
        self.loop_status = self.loop.status(self._now_ns() * 1e-9)
        self.create_timer(LOOP_STATUS_PERIOD, self._update_loop_status)
        self.get_logger().info(loop_rate_line(p.rate, 'rate'))

    def _update_loop_status(self) -> None:
        self.loop_status = self.loop.status(self._now_ns() * 1e-9)

    def _on_params(self, changed: set[str]) -> None:
        p, loop = self.params, self.ik_loop
        if loop.ik is not None:
            loop.ik.set_config(config_from(p.as_dict()))
        loop.twist_timeout = p.twist_timeout
        loop.resync_threshold, loop.revise_twist = p.resync_threshold, p.revise_twist
        loop.follow_error = p.follow_error
        self.measured.timeout = p.state_timeout
        self.frames.configure()

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_twist(self, msg: TwistStamped) -> None:
        v = np.array(six(msg.twist.linear, msg.twist.angular))
        frame = msg.header.frame_id or self.params.frame_prefix + self.params.default_frame
        if not np.all(np.isfinite(v)):
            self.counts['twists_rejected_nonfinite'] += 1
            self.get_logger().warn('twist_cmd rejected: NaN/Inf', throttle_duration_sec=1.0)
            return
        p = self.params
        if (
            np.linalg.norm(v[:3]) > p.max_linear_speed
            or np.linalg.norm(v[3:]) > p.max_angular_speed
        ):
            self.counts['twists_rejected_speed'] += 1
            self.get_logger().warn(
                f'twist_cmd rejected: beyond {p.max_linear_speed} m/s or {p.max_angular_speed} '
                f'rad/s: {v.tolist()}',
                throttle_duration_sec=1.0,
            )
            return
        q = self.ik_loop.ik.q if self.ik_loop.ik is not None else self.model.q_init
        try:
            got = self.frames.accept(v, frame, msg.header.stamp, self._now_ns(), q)
        except TwistRefused as exc:
            self._refused(exc)
            return
        if got is not None:
            self._take_twist(*got)

    def _refused(self, exc: TwistRefused) -> None:
        """Count a refused twist; log it at most once a second per reason."""
        self.counts[exc.counter] += 1
        now = time.monotonic()
        if now - self._refusals_logged.get(exc.counter, -math.inf) >= 1.0:
            self._refusals_logged[exc.counter] = now
            self.get_logger().warn(f'twist_cmd rejected: {exc} ({self.counts[exc.counter]})')

    def _take_twist(self, v: np.ndarray, frame: str) -> None:
        """Hand a checked twist in raptor_base or raptor_tool to the loop (revised at once)."""
        now = self._now_ns() * 1e-9
        self.counts['twists'] += 1
        revise = self.ik_loop.set_twist(v, frame, now)
        if not self.publishing:
            self._tick()  # the first setpoint of a command goes out at once
        elif revise:
            step, remaining = self.ik_loop.revise(now)
            self._publish(step, remaining)

    def _on_jog(self, msg: JointJog) -> None:
        try:
            rates = jog_rates(
                self.joint_names,
                msg.joint_names,
                msg.velocities,
                self.model.velocity_limit,
                msg.displacements,
            )
        except ValueError as exc:
            self.counts['jogs_rejected'] += 1
            self.get_logger().warn(f'rejected: {exc}', throttle_duration_sec=1.0)
            return
        self.counts['jogs'] += 1
        self.ik_loop.set_jog(rates, self._now_ns() * 1e-9)
        if not self.publishing:
            self._tick()

    def _on_owner(self, msg: UInt8) -> None:
        self.owner = owner_name(msg.data)

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            q = joint_vector(self.joint_names, msg.name, msg.position, 'position')
        except ValueError as exc:
            self.counts['joint_states_rejected'] += 1
            self.get_logger().warn(f'joint_states rejected: {exc}', throttle_duration_sec=1.0)
            return
        self.counts['joint_states'] += 1
        self.measured.update(q, self._now_ns() * 1e-9)
        if self.ik_loop.ik is None:
            self.ik_loop.ik = RateIK(
                self.model, config_from(self.params.as_dict()), q0=q, keep_out=self.keep_out
            )
            self.get_logger().info(f'initialised from joint_states: {np.round(q, 4).tolist()}')

    def _on_resync(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.ik_loop.ik is None or self.measured.q is None:
            response.success, response.message = False, 'no joint_states received yet'
            return response
        self.ik_loop.ik.resync(self.measured.q)
        self.frames.reset()
        self.counts['resyncs_requested'] += 1
        response.success, response.message = True, 'resynced to the measured joints'
        return response

    def _tick(self) -> None:
        now = self._now_ns() * 1e-9
        self.counts['cycles'] += 1
        self.loop.tick(now)
        if self.ik_loop.ik is None:
            self._publish_status(WARN, 'waiting for joint_states', self._values)
            return
        commanding = (
            self.ik_loop.commanding(now) or self.frames.twists.waiting or self.params.stabilise
        )
        if not self.publishing and not commanding:
            self.ik_loop.skip(now)
            self.counts['idle_cycles'] += 1
            self._publish_idle_status(now)
            return
        if not self.publishing:
            # A new command: from where the arm is when another owner has moved it.
            if self.ik_loop.ik.deviation(self.measured.q) > CLAIM_RESYNC:
                self.ik_loop.ik.resync(self.measured.q)
                self.frames.stabiliser.reset()
            self.counts['claims'] += 1
            self.publishing = True
        step = self._loop_step(now)
        if step is None:
            return
        if not commanding and not np.any(np.abs(step.qd) > REST_SPEED):
            self.publishing = False  # ramped down: this is the last setpoint
        resyncs = self.ik_loop.counts['resyncs_automatic'] + self.ik_loop.counts['resyncs_lagging']
        if resyncs > self._resyncs_logged:
            self._resyncs_logged = resyncs
            self.get_logger().warn(
                'commanded joints deviated from joint_states (beyond resync_threshold, or '
                f'beyond follow_error for {FOLLOW_RESYNC_AFTER} s): resynced',
                throttle_duration_sec=1.0,
            )
        if self.ik_loop.lagging:
            self.get_logger().warn(
                f'the arm is more than follow_error {self.params.follow_error} rad behind its '
                'setpoint (not following): holding',
                throttle_duration_sec=1.0,
            )
        self._publish(step, 1.0 / self.params.rate)
        self._report(step)

    def _publish_idle_status(self, now: float) -> None:
        """Idle: OK, or ERROR while the measured arm overlaps a keep-out volume.

        The overlap is checked at the status period, not every cycle.
        """
        if now - self._idle_check >= LOOP_STATUS_PERIOD:
            self._idle_check = now
            closest = self.keep_out.query(self.measured.q, 0.0).closest
            self._idle_overlap = closest if closest and closest.distance <= 0.0 else None
        o = self._idle_overlap
        if o is None:
            self._publish_status(OK, f'idle (arm owner: {self.owner})', self._values)
            return
        message = (
            f'inside keep-out: {o.name_a} - {o.name_b} overlap by {-o.distance:.3f} m '
            f'(idle, arm owner: {self.owner})'
        )
        self._publish_status(ERROR, message, self._values)

    def _loop_step(self, now: float):
        """Return the IK's step of this tick: held on a stale state, resynced after one."""
        state = self.measured.status(now)
        if state == RESYNC:
            self.ik_loop.ik.resync(self.measured.q)
            self.frames.reset()
            self.get_logger().info('joint_states fresh again: resynced to the measured joints')
        elif state == STALE:
            self.frames.reset()
            self.get_logger().warn(
                f'joint_states {self.measured.age(now):.3f} s old: holding',
                throttle_duration_sec=1.0,
            )
        else:
            try:
                got = self.frames.twists.retry(self._now_ns(), self.ik_loop.ik.q)
            except TwistRefused as exc:
                self._refused(exc)
                got = None
            if got is not None:
                self.ik_loop.set_twist(*got, now)
                self.counts['twists'] += 1
        self.ik_loop.shape = self.frames.shape(self.ik_loop.ik)
        return self.ik_loop.tick(now, self.measured.q, hold=state == STALE)

    def _publish(self, step, reach_in: float) -> None:
        """Publish one point, reached `reach_in` s after receipt (stamp zero: start on receipt).

        The form a ros2_controllers joint_trajectory_controller accepts.
        """
        msg = JointTrajectory()
        msg.joint_names = self.joint_names
        sec, nanosec = from_ns(round(reach_in * 1e9))
        msg.points = [
            JointTrajectoryPoint(
                positions=step.q.tolist(),
                velocities=step.qd.tolist(),
                accelerations=step.qdd.tolist(),
                time_from_start=Duration(sec=sec, nanosec=nanosec),
            )
        ]
        self.pub.publish(msg)
        self.counts['setpoints'] += 1

    def _report(self, step) -> None:
        res = step.result
        clear = step.clearance
        if clear is not None:
            self.clearance.publish(clear, self.params.safety_margin, self.params.slowdown_distance)
            self.counts['keep_out_cycles'] += clear.limited
        overlap = clear.closest if clear is not None else None
        if step.stale:
            self.counts['stale_cycles'] += 1
        if overlap is not None and overlap.distance <= 0.0:
            level, message = (
                ERROR,
                (
                    f'inside keep-out: {overlap.name_a} - {overlap.name_b} overlap by '
                    f'{-overlap.distance:.3f} m; only motion that goes no deeper'
                ),
            )
        elif self.ik_loop.lagging:
            level, message = (
                WARN,
                f'the arm is more than follow_error {self.params.follow_error} rad behind its '
                'setpoint: holding',
            )
        elif step.stale:
            level, message = OK, 'idle: no fresh twist_cmd, holding'
        elif res.reason is Reason.SINGULAR:
            level, message = ERROR, 'singular Jacobian'
        elif res.reason in _NEAR_SINGULAR or res.condition > self.params.singularity_lower:
            level, message = WARN, 'near singularity'
        elif res.reason is Reason.KEEP_OUT:
            c = clear.closest
            level, message = (
                WARN,
                f'slowed near keep-out: {c.name_a} - {c.name_b} {c.distance:.3f} m',
            )
        elif res.clamped:
            level, message = WARN, 'at joint limit'
        else:
            level, message = OK, 'OK'
        level, message = self.frames.status_over(level, message)
        if not step.stale and (
            res.reason in _NEAR_SINGULAR or res.condition > self.params.singularity_lower
        ):
            self.counts['singularity_cycles'] += 1
        if res.clamped:
            self.counts['joint_limit_cycles'] += 1

        def values() -> dict:
            return {
                'method': self.params.method,
                'reason': res.reason.value,
                'condition': f'{res.condition:.4g}',
                'sigma_min': f'{res.sigma_min:.4g}',
                'manipulability': f'{res.manipulability:.4g}',
                'scale': f'{res.scale:.4g}',
                'clamped': res.clamped,
                **self._keep_out_values(clear),
                **self._values(),
            }

        self._publish_status(level, message, values)

    def _publish_status(self, level: int, message: str, values: Callable[[], dict]) -> None:
        """Publish the status (values built only then) when the diagnostics are due."""
        loop = self.loop_status
        if not self.diag.due(max(level_value(level), loop.level)):
            return
        self.diag.publish(*with_loop_status(level, message, values(), loop))

    @staticmethod
    def _keep_out_values(clear) -> dict:
        c = clear.closest if clear is not None else None
        if c is None:
            return {}
        return {
            'keep_out_closest': f'{c.name_a} - {c.name_b}',
            'keep_out_distance': f'{c.distance:.4f}',
        }

    def _values(self) -> dict:
        """Return the counters plus the matched twist publishers.

        Scripts wait for >= 1 publisher before the joystick.
        """
        return {
            **self.counts,
            **self.ik_loop.counts,
            **self.measured.counts,
            **self.frames.values(),
            'twist_publishers': self.twist_sub.get_publisher_count(),
            'publishing': self.publishing,
            'arm_owner': self.owner,
        }


def main(args: list[str] | None = None) -> None:
    """Console script `dls_ik`."""
    run_node(DlsIkNode, args)


if __name__ == '__main__':
    main()
