"""pose_mover: moves the arm to a named joint pose on request (thin rclpy shell, `PoseMover`).

Services (std_srvs/Trigger): `~/stow`, `~/deploy`, `~/go_to` (the pose named by the parameter
`goal`), `~/abort`. Sub `joint_states` (the six arm joints picked by name) and a `rate` timer
only while a move is pending or running, so that an idle pose_mover costs next to nothing; sub
`arm_owner` (std_msgs/UInt8, latched: trajectory_controller gives the arm to pose_mover when
teleop is idle; the move starts only then, and a move whose arm is taken, by the pilot, is
aborted). Pub `~/joint_setpoint` (one point, as dls_ik's; trajectory_controller passes it on)
every 1/`rate` s while a move runs, once at zero velocity after an abort; `~/state`
(std_msgs/UInt8 `PoseMoverState`, latched) on every change and every 0.5 s while a move is
pending or running; `/diagnostics` (the state in words: 'moving to stow', 'aborted: REASON').
Any request while a move is pending or running aborts it.
"""

from __future__ import annotations

import time
from typing import Any

from builtin_interfaces.msg import Duration
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_description.arm_owner import Owner, owner_name, OWNER_TOPIC, PoseMoverState
from raptor_description.config import load_config
from raptor_description.joint_order import joint_state_vectors
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    LATCHED_QOS,
    lean_publisher,
    lean_subscription,
    loop_rate_line,
    loop_rate_spec,
    OK,
    Params,
    ParamSpec,
    run_node,
    WARN,
)
from raptor_description.ros.params import setting_specs
from raptor_description.ros.stamps import from_ns
from raptor_ik.pose_moves import ABORTED, load_poses, MOVING, PoseError, PoseMover, STOPPING

_CFG = load_config()
#: Period of the state re-publication while a move is pending or running [s] (dls_ik's liveness
#: check).
STATE_PERIOD = 0.5


def _poses_problem(path: str) -> str | None:
    try:
        load_poses(path or None, _CFG)
    except PoseError as exc:
        return f'poses_file: {exc}'
    return None


SPECS = (
    ParamSpec(
        'poses_file',
        '',
        'Named poses YAML; empty = raptor_ik config/poses.yaml.',
        check=_poses_problem,
        read_only=True,
    ),
    ParamSpec('goal', 'ready', 'The pose ~/go_to moves to (a name in the poses file).'),
    loop_rate_spec('rate', 'Setpoint rate while moving [Hz].'),
    ParamSpec(
        'velocity_scale',
        0.5,
        'Fraction of each joint velocity limit (raptor.yaml) a move uses.',
        min=0.01,
        max=1.0,
    ),
    ParamSpec(
        'acceleration_limit',
        1.0,
        'Largest joint acceleration of a move [rad/s^2].',
        min=0.01,
        max=100.0,
    ),
    *setting_specs(
        PoseMover, ('still_speed', 'still_time', 'stop_timeout', 'tolerance', 'settle_timeout')
    ),
)


class PoseMoverNode(Node):
    """The ROS shell: services, joint_states, setpoints, state and diagnostics."""

    def __init__(self) -> None:
        super().__init__('pose_mover')
        self.params = Params(self, SPECS, cross_check=self._cross_check, on_change=self._on_params)
        p = self.params
        self.names = list(_CFG.joints.names)
        self.mover = PoseMover(
            load_poses(p.poses_file or None, _CFG),
            *self._limits(p.as_dict()),
            p.still_speed,
            p.still_time,
            p.stop_timeout,
            p.tolerance,
            p.settle_timeout,
        )
        self.q: np.ndarray | None = None
        self.qd: np.ndarray | None = None
        self.counts = {'setpoints': 0, 'joint_states_rejected': 0}
        self._published_state = ''
        self._state_sent = 0.0
        self.pub = lean_publisher(self, JointTrajectory, '~/joint_setpoint', 10)
        self.state_pub = self.create_publisher(UInt8, '~/state', LATCHED_QOS)
        self.owner = Owner.NONE
        self.create_subscription(UInt8, OWNER_TOPIC, self._on_owner, LATCHED_QOS)
        self._js_sub = None
        self._timer = None
        for name in ('stow', 'deploy'):
            self.create_service(
                Trigger, f'~/{name}', lambda req, res, n=name: self._on_request(n, res)
            )
        self.create_service(
            Trigger, '~/go_to', lambda req, res: self._on_request(self.params.goal, res)
        )
        self.create_service(Trigger, '~/abort', self._on_abort)
        self.diag = DiagnosticsPublisher(self)
        self.create_timer(STATE_PERIOD, self._report)
        self._send_state()
        self.get_logger().info(
            f'poses {", ".join(sorted(self.mover.poses))}; velocity {p.velocity_scale:g} of '
            f'the limits, acceleration {p.acceleration_limit:g} rad/s^2'
        )
        self.get_logger().info(loop_rate_line(p.rate, 'rate'))

    def _cross_check(self, values: dict[str, Any]) -> str | None:
        poses = load_poses(values['poses_file'] or None, _CFG)
        if values['goal'] not in poses:
            return (
                f'goal: {values["goal"]!r} is not a pose in '
                f'the poses file ({", ".join(sorted(poses))})'
            )
        return None

    @staticmethod
    def _limits(values: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        velocity = values['velocity_scale'] * np.array(_CFG.joints.velocity)
        return velocity, np.full(len(velocity), float(values['acceleration_limit']))

    def _on_params(self, changed: set[str]) -> None:
        p, m = self.params, self.mover
        m.velocity, m.acceleration = self._limits(p.as_dict())
        m.still_speed, m.still_time, m.stop_timeout = p.still_speed, p.still_time, p.stop_timeout
        m.tolerance, m.settle_timeout = p.tolerance, p.settle_timeout

    def _now(self) -> float:
        return time.monotonic()

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            self.q, self.qd = joint_state_vectors(self.names, msg)
        except ValueError as exc:
            self.counts['joint_states_rejected'] += 1
            self.get_logger().warn(f'joint_states rejected: {exc}', throttle_duration_sec=1.0)

    def _on_request(self, name: str, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.mover.request(name, self._now())
        self.get_logger().info(f'request {name}: {response.message}')
        if self.mover.state == ABORTED:
            self._hold()
        self._send_state()
        return response

    def _on_abort(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        was = self.mover.status
        response.success = self.mover.abort('abort requested')
        response.message = (
            f'{was} aborted: holding' if response.success else f'nothing to abort ({was})'
        )
        if response.success:
            self.get_logger().warn(response.message)
            self._hold()
        self._send_state()
        return response

    def _hold(self) -> None:
        held = self.mover.hold()
        if held is not None:
            self._publish(held)

    def _on_owner(self, msg: UInt8) -> None:
        was, self.owner = self.owner, msg.data
        granted_before = self.mover.state == STOPPING and was == Owner.POSE_MOVER
        if self.mover.state == MOVING or granted_before:
            if self.owner != Owner.POSE_MOVER:
                self.mover.abort(f'preempted: the arm went to {owner_name(self.owner)}')
                self.get_logger().warn(f'move {self.mover.status}')
                self._send_state()

    def _tick(self) -> None:
        if not self.mover.active:
            return
        setpoint = self.mover.tick(
            self._now(), self.q, self.qd, granted=self.owner == Owner.POSE_MOVER
        )
        if self.mover.state == ABORTED:
            self.get_logger().warn(f'move {self.mover.status}')
            self._hold()
        elif setpoint is not None:
            self._publish(setpoint)
        self._send_state()

    def _follow(self) -> None:
        """Follow joint_states and run the move timer while a move is pending or running only."""
        if self.mover.active and self._timer is None:
            self._js_sub = lean_subscription(
                self, JointState, 'joint_states', self._on_joint_states, 10
            )
            self._timer = self.create_timer(1.0 / self.params.rate, self._tick)
        elif not self.mover.active and self._timer is not None:
            self.destroy_timer(self._timer)
            self.destroy_subscription(self._js_sub)
            self._timer = self._js_sub = None
            self.q = self.qd = None

    def _publish(self, sp) -> None:
        sec, nanosec = from_ns(round(1e9 / self.params.rate))
        msg = JointTrajectory(
            joint_names=self.names,
            points=[
                JointTrajectoryPoint(
                    positions=sp.q.tolist(),
                    velocities=sp.qd.tolist(),
                    accelerations=sp.qdd.tolist(),
                    time_from_start=Duration(sec=sec, nanosec=nanosec),
                )
            ],
        )
        self.pub.publish(msg)
        self.counts['setpoints'] += 1

    def _send_state(self) -> None:
        """~/state on a change, and every STATE_PERIOD while a move is pending or running."""
        self._follow()
        status, now = self.mover.status, self._now()
        if status == self._published_state and not (
            self.mover.active and now - self._state_sent >= STATE_PERIOD
        ):
            return
        if status != self._published_state:
            self.get_logger().info(
                f'state: {status}'
                + (f' ({self.mover.result})' if status == 'idle' and self.mover.result else '')
            )
        self.state_pub.publish(UInt8(data=int(self._typed_state())))
        self._published_state, self._state_sent = status, now

    def _typed_state(self) -> PoseMoverState:
        return {
            STOPPING: PoseMoverState.WAITING,
            MOVING: PoseMoverState.MOVING,
            ABORTED: PoseMoverState.ABORTED,
        }.get(self.mover.state, PoseMoverState.IDLE)

    def _report(self) -> None:
        self._send_state()
        m = self.mover
        values = {
            'state': m.status,
            'target': m.target,
            'last_result': m.result,
            **m.counts,
            **self.counts,
            'move_duration_s': f'{m.move.duration:.3f}' if m.move is not None else '',
        }
        self.diag.publish(WARN if m.state == ABORTED else OK, m.status, values)


def main(args: list[str] | None = None) -> None:
    """Console script `pose_mover`."""
    run_node(PoseMoverNode, args)


if __name__ == '__main__':
    main()
