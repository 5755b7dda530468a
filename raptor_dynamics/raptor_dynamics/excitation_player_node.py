"""Node `excitation_player`: plays an excitation trajectory (excitation.py) on the arm.

A joint-space profile for identification runs (sim.sh / hil.sh `--profile excitation`): once
a first `joint_states` has arrived, the `follow_joint_trajectory` action server
(trajectory_controller) is up and holds the arm (its first `joint_setpoint`: it has joint states
too), it waits `start_delay` s, then sends the whole profile once as a
FollowJointTrajectory goal, as any other client of the arm's joint_trajectory_controller would:
from the measured position to the trajectory's start (quintic, zero velocity and acceleration at
both ends, `approach_time` s, skipped when the arm is already there), then `periods` periods, a
point every `point_period` s (positions, velocities, accelerations), at rest at the end. Logs
'profile excitation started' when it sends and 'profile excitation finished' when the goal
succeeds (the graph scripts time a run from these lines); after the end the arm is held at the
last point. A goal that does not succeed (refused by the controller's checks of the whole path,
limits and keep-out, aborted, or no server within `server_timeout` s) is an ERROR line 'profile
excitation failed: <reason>' and the process exits 1. A stop before the end cancels the goal.
"""

from __future__ import annotations

from control_msgs.action import FollowJointTrajectory
import numpy as np
from rclpy.action import ActionClient
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from raptor_description.config import load_config
from raptor_description.joint_order import joint_vector
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    OK,
    Params,
    run_node,
)
from raptor_dynamics.excitation import (
    default_excitation_path,
    ExcitationProfile,
    load_trajectory,
)
from raptor_dynamics.excitation_msg import trajectory_message
from raptor_dynamics.excitation_player_params import SPECS

_CFG = load_config()
NAMES = list(_CFG.joints.names)
#: FollowJointTrajectory's result codes by value, for the log.
RESULT_CODES = {
    getattr(FollowJointTrajectory.Result, n): n
    for n in (
        'SUCCESSFUL',
        'INVALID_GOAL',
        'INVALID_JOINTS',
        'OLD_HEADER_TIMESTAMP',
        'PATH_TOLERANCE_VIOLATED',
        'GOAL_TOLERANCE_VIOLATED',
    )
}


class ExcitationPlayer(Node):
    """Waits for the server and the arm, sends the profile, follows the goal to its end."""

    def __init__(self) -> None:
        super().__init__('excitation_player')
        self.params = Params(self, SPECS)
        p = self.params
        self.traj = load_trajectory(p.trajectory_file or default_excitation_path())
        self.exit_code: int | None = None  # set: run_nodes ends the process with it
        self._action = ActionClient(self, FollowJointTrajectory, 'follow_joint_trajectory')
        self.create_subscription(JointState, 'joint_states', self._on_state, 10)
        self._held = False  # trajectory_controller published a setpoint
        self.create_subscription(JointTrajectory, 'joint_setpoint', self._on_setpoint, 1)
        self._q: np.ndarray | None = None
        self._profile: ExcitationProfile | None = None
        self._ready_ns: int | None = None
        self._first_state_ns: int | None = None
        self._sent_ns: int | None = None
        self._goal_future = None
        self._handle = None
        self._result_future = None
        self._state = 'waiting'
        self._diag = DiagnosticsPublisher(self)
        self.create_timer(p.publish_period, self._tick)
        self.create_timer(1.0, self._report)

    def _on_state(self, msg: JointState) -> None:
        try:
            self._q = joint_vector(NAMES, msg.name, msg.position, 'position')
        except ValueError:
            return  # not the arm's six joints (or non-finite): wait for one that is

    def _on_setpoint(self, msg: JointTrajectory) -> None:
        self._held = True

    def _report(self) -> None:
        level = ERROR if self._state.startswith('failed') else OK
        self._diag.publish(level, self._state, {'state': self._state})

    def _fail(self, reason: str) -> None:
        self._state = f'failed: {reason}'
        self.get_logger().error(f'profile excitation failed: {reason}')
        self._report()
        self.exit_code = 1

    def _tick(self) -> None:
        if self.exit_code is not None:
            return
        p = self.params
        now = self.get_clock().now().nanoseconds
        if self._state == 'waiting':
            self._wait(now)
        elif self._state == 'sent':
            self._on_sent(now)
        elif self._state == 'playing' and self._result_future.done():
            self._on_result(self._result_future.result().result)
        elif self._state == 'playing' and self._sent_ns is not None:
            late = (now - self._sent_ns) * 1e-9 - self._profile.duration
            if late > p.server_timeout:
                self._fail(f'no result from follow_joint_trajectory {late:.0f} s after the end')

    def _wait(self, now: int) -> None:
        p = self.params
        if self._q is None:
            return
        self._first_state_ns = self._first_state_ns or now
        if not (self._action.server_is_ready() and self._held):
            if now - self._first_state_ns > p.server_timeout * 1e9:
                missing = (
                    'no hold (joint_setpoint) from trajectory_controller'
                    if self._action.server_is_ready()
                    else 'no follow_joint_trajectory action server'
                )
                self._fail(
                    f'{missing} within {p.server_timeout:g} s (is trajectory_controller running?)'
                )
            return
        self._ready_ns = self._ready_ns or now
        if now - self._ready_ns < p.start_delay * 1e9:
            return
        self._profile = ExcitationProfile(self.traj, self._q, p.periods, p.approach_time)
        self._sent_ns = max(now, 1)  # a zero stamp would mean "on receipt" to the controller
        goal = FollowJointTrajectory.Goal(
            trajectory=trajectory_message(self._profile, p.point_period, self._sent_ns)
        )
        self._goal_future = self._action.send_goal_async(goal)
        self._state = 'sent'
        self.get_logger().info(
            f'profile excitation started: {self._profile.duration:.1f} s '
            f'({self._profile.approach:.1f} s approach, {p.periods} x {self.traj.period} s)'
        )

    def _on_sent(self, now: int) -> None:
        if not self._goal_future.done():
            if now - self._sent_ns > self.params.server_timeout * 1e9:
                self._fail(f'no answer to the goal within {self.params.server_timeout:g} s')
            return
        self._handle = self._goal_future.result()
        if not self._handle.accepted:
            self._fail('follow_joint_trajectory rejected the goal')
            return
        self._result_future = self._handle.get_result_async()
        self._state = 'playing'

    def _on_result(self, result) -> None:
        if result.error_code != FollowJointTrajectory.Result.SUCCESSFUL:
            code = RESULT_CODES.get(result.error_code, str(result.error_code))
            self._fail(f'trajectory_controller: {code}: {result.error_string}')
            return
        self._state = 'finished'
        self.get_logger().info('profile excitation finished')

    def close(self) -> None:
        """Cancel a goal still running (a stop before the end): the controller stops the arm."""
        if self._state == 'playing' and not self._result_future.done():
            self._handle.cancel_goal_async()
            self.get_logger().info('profile excitation canceled')


def main(args: list[str] | None = None) -> int:
    """Console script `excitation_player`: exit 1 when the profile failed."""
    return run_node(ExcitationPlayer, args)
