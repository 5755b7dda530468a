"""Caps on what a message may hold, checked before any per-element work (issue 29, attack 9)."""

from types import SimpleNamespace

from raptor_description.message_caps import (
    goal_problem,
    MAX_JOINT_NAMES,
    MAX_TRAJECTORY_BYTES,
    MAX_TRAJECTORY_POINTS,
    size_problem,
    trajectory_problem,
)

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]


def _trajectory(points: int, values: int = 6) -> SimpleNamespace:
    """Return a JointTrajectory's shape (trajectory_problem reads only the lengths)."""
    point = SimpleNamespace(positions=[0.0] * values, velocities=[], accelerations=[], effort=[])
    return SimpleNamespace(joint_names=list(NAMES), points=[point] * points)


def test_trajectory_counts_are_capped():
    assert trajectory_problem(_trajectory(MAX_TRAJECTORY_POINTS)) is None
    assert trajectory_problem(_trajectory(MAX_TRAJECTORY_POINTS + 1)) == (
        f'{MAX_TRAJECTORY_POINTS + 1} trajectory points, more than {MAX_TRAJECTORY_POINTS}'
    )
    assert trajectory_problem(_trajectory(3, values=100)) == (
        'points[0].positions: 100 values for 6 joints'
    )
    long = _trajectory(1)
    long.joint_names = ['x' * 300]
    assert 'more than 256' in trajectory_problem(long)


def test_serialized_sizes_are_capped_before_deserializing():
    assert size_problem(bytes(100), MAX_TRAJECTORY_BYTES, 'joint_setpoint') is None
    assert size_problem(bytes(MAX_TRAJECTORY_BYTES + 1), MAX_TRAJECTORY_BYTES, 'x') == (
        f'x: {MAX_TRAJECTORY_BYTES + 1} bytes, more than {MAX_TRAJECTORY_BYTES} (refused unread)'
    )


def test_goal_counts_are_capped_in_every_list_a_goal_holds():
    """A FollowJointTrajectory goal: trajectory, multi-DOF trajectory, both tolerance lists."""

    def goal(points=1, multi=0, tolerances=1):
        return SimpleNamespace(
            trajectory=_trajectory(points),
            multi_dof_trajectory=SimpleNamespace(joint_names=[], points=[None] * multi),
            path_tolerance=[SimpleNamespace(name=NAMES[0])] * tolerances,
            goal_tolerance=[],
        )

    assert goal_problem(goal()) is None
    assert goal_problem(goal(points=MAX_TRAJECTORY_POINTS + 1)) == (
        f'trajectory: {MAX_TRAJECTORY_POINTS + 1} trajectory points, more than '
        f'{MAX_TRAJECTORY_POINTS}'
    )
    assert goal_problem(goal(multi=MAX_TRAJECTORY_POINTS + 1)).startswith(
        f'multi_dof_trajectory: {MAX_TRAJECTORY_POINTS + 1} points'
    )
    assert goal_problem(goal(tolerances=MAX_JOINT_NAMES + 1)) == (
        f'path_tolerance: {MAX_JOINT_NAMES + 1} names, more than {MAX_JOINT_NAMES}'
    )
