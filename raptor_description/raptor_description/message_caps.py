"""Caps on what a message may hold, checked before any per-element work (pure).

A node that takes commands from the graph checks the size of a serialized message before it
deserializes it (`size_problem`, on a raw subscription), and the counts and string lengths of a
message before it converts any element (`names_problem`, `trajectory_problem`; an action goal,
which rclpy hands over deserialized, in the goal callback: `goal_problem`); joint_order's
`joint_vector` applies `names_problem` to every JointState and JointTrajectory it reads. The caps
are above what the arm's graph sends (7 names, one setpoint point, the 3000-point trajectory of an
identification run) and bound what one message costs a loop (10^5 points blocked the controller
for 5.5 s).
"""

from __future__ import annotations

from typing import Any, Sequence

from raptor_description.joint_trajectory import MAX_POINTS

#: Joint names in one JointState / JointTrajectory (a vehicle-wide message may carry more joints
#: than the arm's seven).
MAX_JOINT_NAMES = 256
#: Characters in one joint name.
MAX_NAME_LENGTH = 256
#: Points in one JointTrajectory (100 s at the 100 Hz loop): the JTC-style acceptor's own cap.
MAX_TRAJECTORY_POINTS = MAX_POINTS
#: Serialized bytes of one JointTrajectory (MAX_TRAJECTORY_POINTS points of six joints with
#: positions, velocities and accelerations take about 1.7 MB).
MAX_TRAJECTORY_BYTES = 4 << 20
#: Serialized bytes of one effort_cmd (six doubles take 68).
MAX_EFFORT_CMD_BYTES = 4096


def size_problem(data: bytes, limit: int, what: str) -> str | None:
    """Why a serialized message is refused unread (more than `limit` bytes), or None."""
    if len(data) > limit:
        return f'{what}: {len(data)} bytes, more than {limit} (refused unread)'
    return None


def names_problem(names: Sequence[str], field: str = 'names') -> str | None:
    """Why a list of joint names is refused before it is read (too many, too long), or None."""
    if len(names) > MAX_JOINT_NAMES:
        return f'{field}: {len(names)} names, more than {MAX_JOINT_NAMES}'
    long = next((i for i, n in enumerate(names) if len(n) > MAX_NAME_LENGTH), None)
    if long is not None:
        return (
            f'{field}: name {long} has {len(names[long])} characters, more than {MAX_NAME_LENGTH}'
        )
    return None


def trajectory_problem(msg: Any) -> str | None:
    """Why a JointTrajectory is refused before any point is read, or None.

    Too many points, too many or too long joint names, or a point with more values than names.
    """
    points = msg.points
    if len(points) > MAX_TRAJECTORY_POINTS:
        return f'{len(points)} trajectory points, more than {MAX_TRAJECTORY_POINTS}'
    problem = names_problem(msg.joint_names, 'joint_names')
    if problem:
        return problem
    n = len(msg.joint_names)
    for i, p in enumerate(points):
        for field in ('positions', 'velocities', 'accelerations', 'effort'):
            if len(getattr(p, field)) > n:
                return f'points[{i}].{field}: {len(getattr(p, field))} values for {n} joints'
    return None


def goal_problem(goal: Any) -> str | None:
    """Why a FollowJointTrajectory goal is refused before any element is read, or None.

    Its trajectory as `trajectory_problem`; its multi-DOF trajectory, path and goal tolerances
    no longer than the caps on points and names.
    """
    problem = trajectory_problem(goal.trajectory)
    if problem:
        return f'trajectory: {problem}'
    multi = goal.multi_dof_trajectory
    if len(multi.points) > MAX_TRAJECTORY_POINTS:
        return (
            f'multi_dof_trajectory: {len(multi.points)} points, more than {MAX_TRAJECTORY_POINTS}'
        )
    problem = names_problem(multi.joint_names, 'multi_dof_trajectory.joint_names')
    if problem:
        return problem
    for field in ('path_tolerance', 'goal_tolerance'):
        problem = names_problem([t.name for t in getattr(goal, field)], field)
        if problem:
            return problem
    return None
