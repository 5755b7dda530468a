"""Node `trajectory_controller`: the one writer of joint_setpoint and gripper_cmd.

It passes on the setpoints of the arm's owner (`raptor_control.arbiter`: the pilot first) and
runs the joint_trajectory_controller of the arm (`raptor_control.jtc`) and the jaw's gripper
goals (`raptor_control.jaw_goal`). Sub `joint_states`, `teleop/joint_setpoint` (dls_ik),
`pose_mover/joint_setpoint`, `pose_mover/state` (std_msgs/UInt8, latched), `joint_trajectory`
(trajectory_msgs/JointTrajectory), `teleop/gripper_cmd` (std_msgs/Float64, joy_to_twist's jaw
rate). Pub `joint_setpoint` (one point, as joint_trajectory_controller's command: passed on as
each source's setpoint arrives, one per joint state while a trajectory or a stop runs, the hold
every `hold_period` otherwise), `gripper_cmd`, `controller_state`
(control_msgs/JointTrajectoryControllerState), `arm_owner` (std_msgs/UInt8 `Owner`, latched),
/diagnostics (the owner and why, the counters). Actions `follow_joint_trajectory`
(control_msgs/FollowJointTrajectory, feedback every cycle) and `gripper_cmd`
(control_msgs/GripperCommand). Every refused input is counted and logged; none moves the arm. A
second joint_trajectory publisher (ros.writer_guard) stops its trajectory, and the topic is
ignored from then on (ERROR naming the writers).
"""

from __future__ import annotations

import itertools
from typing import Any

from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory, GripperCommand
from control_msgs.msg import JointTrajectoryControllerState
import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, UInt8
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_control.arbiter import Arbiter, ArbiterConfig, Output
from raptor_control.jaw_goal import JawGoal, JawGoalConfig, JawResult
from raptor_control.jtc import CANCELED, Goal, JtcCore, Outcome, SUCCESSFUL
from raptor_control.path_check import ArmPathCheck
from raptor_control.spline import State
from raptor_control.tolerances import for_goal, Tolerances
from raptor_control.trajectory_controller_params import SPECS
from raptor_description.arm_owner import (
    owner_name,
    OWNER_TOPIC,
    POSE_MOVER_STATE_TOPIC,
    PoseMoverState,
)
from raptor_description.config import load_config
from raptor_description.joint_order import joint_state_vectors
from raptor_description.joint_trajectory import (
    check_trajectory,
    Limits,
    Rejected,
    Rules,
)
from raptor_description.message_caps import goal_problem, MAX_TRAJECTORY_BYTES, size_problem
from raptor_description.ros.node import (
    DiagnosticsPublisher,
    ERROR,
    LATCHED_QOS,
    lean_publisher,
    lean_subscription,
    loop_rate_line,
    OK,
    Params,
    run_node,
    WARN,
)
from raptor_description.ros.stamps import from_s, to_s
from raptor_description.ros.writer_guard import WriterGuard
from raptor_dynamics.model import RaptorModel
from raptor_ik.keep_out import KeepOut, load_keep_out

_CFG = load_config()
NAMES = tuple(_CFG.joints.names)
N = len(NAMES)
JAW = _CFG.jaw


def _stamp_state(state: State) -> JointTrajectoryPoint:
    return JointTrajectoryPoint(
        positions=state.q.tolist(),
        velocities=state.qd.tolist(),
        accelerations=state.qdd.tolist(),
    )


class TrajectoryController(Node):
    """The ROS shell: inputs to the arbiter, its setpoints out, actions and diagnostics."""

    def __init__(self) -> None:
        super().__init__('trajectory_controller')
        self.params = Params(self, SPECS, on_change=self._on_params)
        p = self.params
        model = RaptorModel.default()
        self.keep_out = KeepOut(model, load_keep_out(p.keep_out_file or None))
        self.jtc = JtcCore(NAMES, 1.0 / p.rate, self._path_problem)
        self.arbiter = Arbiter(self._arbiter_config(), self.jtc)
        self.jaw = JawGoal(
            JawGoalConfig(JAW.position_lower, JAW.position_upper, JAW.effort, p.jaw_tolerance)
        )
        self._rules()
        self.counts = dict.fromkeys(
            (
                'joint_states',
                'joint_states_rejected',
                'trajectories_rejected',
                'goals_rejected',
                'goals_succeeded',
                'goals_aborted',
                'setpoints_rejected',
                'gripper_rejected',
                'gripper_goals_rejected',
            ),
            0,
        )
        self.last_rejection = ''
        self.measured: State | None = None
        self.jaw_opening: float | None = None
        self._results: dict[Any, tuple[Any, Future]] = {}
        self._jaw_results: dict[Any, tuple[Any, Future]] = {}
        self._tags = itertools.count(1)
        self._jaw_teleop_at = -float('inf')
        self.pub = lean_publisher(self, JointTrajectory, 'joint_setpoint', 10)
        self.gripper_pub = lean_publisher(self, Float64, 'gripper_cmd', 10)
        self.state_pub = lean_publisher(
            self, JointTrajectoryControllerState, 'controller_state', 10
        )
        self.owner_pub = self.create_publisher(UInt8, OWNER_TOPIC, LATCHED_QOS)
        self.diag = DiagnosticsPublisher(self)
        lean_subscription(self, JointState, 'joint_states', self._on_state, 1)
        lean_subscription(self, JointTrajectory, 'teleop/joint_setpoint', self._on_teleop, 10)
        lean_subscription(self, JointTrajectory, 'pose_mover/joint_setpoint', self._on_pose, 10)
        lean_subscription(
            self, JointTrajectory, 'joint_trajectory', self._on_trajectory_bytes, 10, raw=True
        )
        self._topic_guard = WriterGuard(self, 'joint_trajectory', self._on_writer_fault)
        self._topic_tag = None  # the last joint_trajectory's goal
        lean_subscription(self, Float64, 'teleop/gripper_cmd', self._on_jaw_teleop, 10)
        self.create_subscription(UInt8, POSE_MOVER_STATE_TOPIC, self._on_pose_state, LATCHED_QOS)
        ActionServer(
            self,
            FollowJointTrajectory,
            'follow_joint_trajectory',
            self._execute,
            goal_callback=self._on_goal,
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
        )
        ActionServer(
            self,
            GripperCommand,
            'gripper_cmd',
            self._execute_jaw,
            goal_callback=lambda goal: GoalResponse.ACCEPT,
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
        )
        self.timer = self.create_timer(p.hold_period, self._on_timer)
        self.owner_pub.publish(UInt8(data=int(self.arbiter.owner)))
        self.get_logger().info(
            f'trajectory_controller: loop {p.rate:g} Hz, hold every {p.hold_period:g} s; '
            f'{len(self.keep_out.volumes)} keep-out volumes'
        )
        self.get_logger().info(loop_rate_line(p.rate, 'rate'))

    # ---- parameters --------------------------------------------------------------------------
    def _arbiter_config(self) -> ArbiterConfig:
        p = self.params
        return ArbiterConfig(
            1.0 / p.rate,
            p.teleop_timeout,
            p.pose_timeout,
            p.hold_period,
            p.stop_deceleration,
            p.handover_acceleration,
        )

    def _rules(self) -> None:
        p = self.params
        self.limits = Limits.of_arm(_CFG, p.acceleration_limit)
        self.path_check = ArmPathCheck(
            self.limits, NAMES, 1.0 / p.rate, self.keep_out, p.safety_margin
        )
        self.trajectory_rules = Rules(
            NAMES, self.limits, allow_partial=p.allow_partial_joints_goal
        )
        self.source_rules = Rules(NAMES, self.limits, allow_moving_end=True, one_point=True)
        self.default_tolerances = Tolerances.defaults(
            p.path_tolerance, p.goal_tolerance, p.stopped_velocity_tolerance, p.goal_time
        )

    def _on_params(self, changed: set[str]) -> None:
        self.arbiter.config = self._arbiter_config()
        self.jaw.config.tolerance = self.params.jaw_tolerance
        self.jaw.config.allow_stalling = self.params.allow_stalling
        self._rules()
        if 'hold_period' in changed:
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(self.params.hold_period, self._on_timer)

    def _path_problem(self, spline, now: float) -> str | None:
        return self.path_check(spline, now)

    # ---- inputs ------------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _reject(self, counter: str, what: str, reason: str) -> None:
        self.counts[counter] += 1
        self.last_rejection = f'{what}: {reason}'
        self.get_logger().warning(f'{what} rejected: {reason}', throttle_duration_sec=1.0)

    def _on_state(self, msg: JointState) -> None:
        try:
            q, qd = joint_state_vectors(NAMES, msg)
        except ValueError as exc:
            self._reject('joint_states_rejected', 'joint_states', str(exc))
            return
        self.counts['joint_states'] += 1
        if JAW.name in msg.name:
            self.jaw_opening = float(msg.position[list(msg.name).index(JAW.name)])
        self.measured = State(q, qd)
        now = self._now()
        if self.arbiter.command is None:
            self._apply(self.arbiter.start(q, now), now)
        out = self.arbiter.on_state(now, self.measured)
        self._apply(out, now)
        if out.step is not None and out.step.desired is not None:
            self._feedback(out, now)
        self._jaw_cycle(now)

    def _source(self, msg: JointTrajectory, what: str) -> tuple[State, float] | None:
        try:
            t = check_trajectory(self.source_rules, msg.joint_names, msg.points)
        except Rejected as exc:
            self._reject('setpoints_rejected', what, exc.reason)
            return None
        qd = t.qd[0] if t.qd is not None else None
        qdd = t.qdd[0] if t.qdd is not None else None
        return State(t.q[0], qd, qdd), float(t.times[0])

    def _on_teleop(self, msg: JointTrajectory) -> None:
        got = self._source(msg, 'teleop/joint_setpoint')
        if got is not None:
            now = self._now()
            self._apply(self.arbiter.on_teleop(got[0], got[1], now), now)

    def _on_pose(self, msg: JointTrajectory) -> None:
        got = self._source(msg, 'pose_mover/joint_setpoint')
        if got is not None:
            now = self._now()
            self._apply(self.arbiter.on_pose_setpoint(got[0], got[1], now), now)

    def _on_pose_state(self, msg: UInt8) -> None:
        try:
            state = PoseMoverState(msg.data)
        except ValueError:
            self._reject('setpoints_rejected', 'pose_mover/state', f'unknown value {msg.data}')
            return
        now = self._now()
        self._apply(self.arbiter.on_pose_state(state, now), now)

    def _submit(self, trajectory: JointTrajectory, tolerances: Tolerances, tag: Any) -> list:
        """Check and queue a trajectory; the outcomes (its refusal among them)."""
        try:
            traj = check_trajectory(
                self.trajectory_rules, trajectory.joint_names, trajectory.points
            )
        except Rejected as exc:
            return [Outcome(tag, {'INVALID_JOINTS': -2}.get(exc.code, -1), exc.reason)]
        now = self._now()
        out = self.arbiter.submit(Goal(traj, to_s(trajectory.header.stamp), tolerances, tag), now)
        outcomes, out.outcomes = out.outcomes, []
        self._apply(out, now)
        return outcomes

    def _on_trajectory_bytes(self, data: bytes) -> None:
        """Refuse an oversized joint_trajectory unread (message_caps), else take it."""
        problem = size_problem(data, MAX_TRAJECTORY_BYTES, 'joint_trajectory')
        if problem:
            self._reject('trajectories_rejected', 'joint_trajectory', problem)
            return
        self._on_trajectory(deserialize_message(data, JointTrajectory))

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        if not self._topic_guard.admit():
            self._reject('trajectories_rejected', 'joint_trajectory', 'a second writer')
            return
        tag = self._topic_tag = f'topic#{next(self._tags)}'
        for o in self._submit(msg, self.default_tolerances, tag):
            self._end(o)

    def _on_writer_fault(self, fault) -> None:
        """Stop the topic's trajectory and ignore the topic for good: a second writer."""
        now = self._now()
        self._apply(self.arbiter.cancel(self._topic_tag, now), now)
        self._report(force=True)

    def _on_goal(self, goal: FollowJointTrajectory.Goal) -> GoalResponse:
        """Refuse a goal beyond the caps (message_caps) before any of its points is read."""
        problem = goal_problem(goal)
        if problem:
            self._reject('goals_rejected', 'follow_joint_trajectory goal', problem)
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _execute(self, handle) -> FollowJointTrajectory.Result:
        goal = handle.request
        tag = f'goal#{next(self._tags)}'
        future = Future()
        self._results[tag] = (handle, future)
        tolerances = for_goal(
            self.default_tolerances,
            NAMES,
            goal.path_tolerance,
            goal.goal_tolerance,
            to_s(goal.goal_time_tolerance),
        )
        for problem in tolerances.problems:
            self.get_logger().error(problem)
        if len(goal.multi_dof_trajectory.points) or len(goal.multi_dof_trajectory.joint_names):
            self._end(Outcome(tag, -2, 'multi_dof_trajectory: the arm has no multi-DOF joints'))
        else:
            for o in self._submit(goal.trajectory, tolerances, tag):
                self._end(o)
        return await future

    # ---- outputs -----------------------------------------------------------------------------
    def _apply(self, out: Output, now: float) -> None:
        if out.setpoint is not None:
            msg = JointTrajectory(joint_names=list(NAMES))
            point = _stamp_state(out.setpoint)
            sec, nanosec = from_s(out.reach_in)
            point.time_from_start = Duration(sec=sec, nanosec=nanosec)
            msg.points = [point]
            self.pub.publish(msg)
        if out.owner is not None:
            owner, why = out.owner
            self.owner_pub.publish(UInt8(data=int(owner)))
            self.get_logger().info(f'arm owner: {owner_name(owner)} ({why})')
            self._report(force=True)
        for o in out.outcomes:
            self._end(o)

    def _end(self, outcome: Outcome) -> None:
        """Deliver a goal's outcome: its action result, or a log line for a topic trajectory."""
        entry = self._results.pop(outcome.tag, None)
        ok = outcome.code == SUCCESSFUL
        if not ok and outcome.code != CANCELED:
            self._reject(
                'goals_rejected' if entry else 'trajectories_rejected', outcome.tag, outcome.text
            )
        if entry is None:
            return
        handle, future = entry
        result = FollowJointTrajectory.Result(
            error_code=0 if outcome.code == CANCELED else outcome.code,
            error_string=outcome.text,
        )
        if ok:
            handle.succeed()
            self.counts['goals_succeeded'] += 1
        elif outcome.code == CANCELED:
            handle.canceled()
        else:
            handle.abort()
            self.counts['goals_aborted'] += 1
        future.set_result(result)

    def _feedback(self, out: Output, now: float) -> None:
        step, m = out.step, self.measured
        actual = JointTrajectoryPoint(positions=m.q.tolist())
        if m.qd is not None:
            actual.velocities = m.qd.tolist()
        desired = _stamp_state(step.desired)
        error = JointTrajectoryPoint(positions=step.error.q.tolist())
        if step.error.qd is not None:
            error.velocities = step.error.qd.tolist()
        stamp = self.get_clock().now().to_msg()
        entry = self._results.get(step.active_tag)
        if entry is not None:
            fb = FollowJointTrajectory.Feedback(
                joint_names=list(NAMES), desired=desired, actual=actual, error=error
            )
            fb.header.stamp = stamp
            entry[0].publish_feedback(fb)
        state = JointTrajectoryControllerState(
            joint_names=list(NAMES),
            reference=desired,
            feedback=actual,
            error=error,
            output=_stamp_state(self.arbiter.command),
            speed_scaling_factor=1.0,
        )
        state.header.stamp = stamp
        self.state_pub.publish(state)

    def _on_timer(self) -> None:
        now = self._now()
        self._apply(self.arbiter.on_timer(now), now)
        for tag, (handle, _) in list(self._results.items()):
            if handle.is_cancel_requested:
                self._apply(self.arbiter.cancel(tag, now), now)
        self._report()

    # ---- the jaw -----------------------------------------------------------------------------
    def _on_jaw_teleop(self, msg: Float64) -> None:
        value = float(msg.data)
        if not (np.isfinite(value) and -1.0 <= value <= 1.0):
            self._reject('gripper_rejected', 'teleop/gripper_cmd', f'{value} is not in [-1, 1]')
            return
        self._jaw_teleop_at = self._now()
        if self.jaw.active:
            self._jaw_end(self.jaw.stop("preempted by the pilot's jaw buttons"))
        self.gripper_pub.publish(Float64(data=value))

    def _jaw_cycle(self, now: float) -> None:
        if not self.jaw.active or self.jaw_opening is None:
            return
        tag = self.jaw.tag
        handle = self._jaw_results[tag][0]
        if handle.is_cancel_requested:
            self.gripper_pub.publish(Float64(data=0.0))
            self._jaw_end(self.jaw.stop('canceled'), canceled=True)
            return
        rate, result = self.jaw.update(now, self.jaw_opening)
        self.gripper_pub.publish(Float64(data=rate))
        fb = GripperCommand.Feedback(position=self.jaw_opening, reached_goal=False)
        handle.publish_feedback(fb)
        if result is not None:
            self._jaw_end(result)

    async def _execute_jaw(self, handle) -> GripperCommand.Result:
        cmd = handle.request.command
        tag = f'jaw#{next(self._tags)}'
        future = Future()
        self._jaw_results[tag] = (handle, future)
        problem = self.jaw.problem(cmd.position, cmd.max_effort)
        if problem is None and self._now() - self._jaw_teleop_at <= self.params.teleop_timeout:
            problem = "the pilot's jaw buttons have the jaw"
        if problem is None and self.jaw_opening is None:
            problem = 'no joint_states with the jaw yet'
        if problem:
            self._reject('gripper_goals_rejected', 'gripper goal', problem)
            self._jaw_end(JawResult(tag, self.jaw_opening or 0.0, False, False, False, problem))
        else:
            replaced = self.jaw.start(tag, cmd.position)
            if replaced is not None:
                self._jaw_end(replaced)
        return await future

    def _jaw_end(self, result: JawResult | None, canceled: bool = False) -> None:
        if result is None:
            return
        entry = self._jaw_results.pop(result.tag, None)
        if entry is None:
            return
        handle, future = entry
        if canceled:
            handle.canceled()
        elif result.succeeded:
            handle.succeed()
        else:
            handle.abort()
            self.get_logger().warning(f'gripper goal aborted: {result.text}')
        effort = JAW.effort if result.stalled else 0.0
        future.set_result(
            GripperCommand.Result(
                position=result.position,
                effort=effort,
                stalled=result.stalled,
                reached_goal=result.reached,
            )
        )

    # ---- diagnostics -------------------------------------------------------------------------
    def _report(self, force: bool = False) -> None:
        a = self.arbiter
        values = {
            'owner': owner_name(a.owner),
            'owner_reason': a.reason,
            'pose_mover': a.pose_state.name.lower(),
            'jaw_goal': 'running' if self.jaw.active else 'none',
            **self.counts,
            **a.counts,
            **{f'trajectories_{k}': v for k, v in self.jtc.counts.items()},
            'last_rejection': self.last_rejection,
        }
        values.update(self._topic_guard.values())
        level = WARN if a.command is None else OK
        text = (
            'waiting for joint_states'
            if a.command is None
            else f'owner {owner_name(a.owner)}: {a.reason}'
        )
        if self._topic_guard.fault:
            level, text = ERROR, f'{self._topic_guard.problem()}; ignored; {text}'
        self.diag.publish(level, text, values, force=force)


def main(args: list[str] | None = None) -> None:
    """Console script `trajectory_controller`."""
    run_node(TrajectoryController, args)
