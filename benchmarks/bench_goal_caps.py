"""What an oversized FollowJointTrajectory goal costs before trajectory_controller's goal caps.

rclpy hands an action server its goal deserialized; trajectory_controller's goal callback then
refuses one beyond the caps (`raptor_description.message_caps.goal_problem`) before any point is
read. This measures both parts for goals of 10 001 and 10^5 points (six positions and velocities
each): the deserialisation of the SendGoal request (rclpy, as the server takes it) and the cap
check. Take the live lock first (`flock /tmp/raptor-live.lock ...`): the figures are CPU time on
shared cores.

    .venv/bin/python benchmarks/bench_goal_caps.py [--out benchmarks/results/goal_caps.json]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import time

from bench_common import write_results
from control_msgs.action import FollowJointTrajectory
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from raptor_description.message_caps import goal_problem

NAMES = [f'raptor_joint{i}' for i in range(1, 7)]
REQUEST = FollowJointTrajectory.Impl.SendGoalService.Request


def _best(fn, repeat: int) -> float:
    """Best of `repeat` calls [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    """Time the deserialisation and the cap check; print and save them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', type=Path, default=Path('benchmarks/results/goal_caps.json'))
    a = ap.parse_args()
    results: dict = {'load_avg_1min': round(os.getloadavg()[0], 2), 'goals': []}
    for points in (10_001, 100_000):
        goal = FollowJointTrajectory.Goal()
        point = JointTrajectoryPoint(positions=[0.0] * 6, velocities=[0.0] * 6)
        goal.trajectory = JointTrajectory(joint_names=NAMES, points=[point] * points)
        data = serialize_message(REQUEST(goal=goal))
        taken = deserialize_message(data, REQUEST).goal
        row = {
            'points': points,
            'bytes': len(data),
            'deserialise_ms': round(_best(lambda: deserialize_message(data, REQUEST), 3) * 1e3, 1),
            'goal_caps_ms': round(_best(lambda: goal_problem(taken), 3) * 1e3, 3),
            'refused': goal_problem(taken),
        }
        print(row)
        results['goals'].append(row)
    results['load_avg_1min_end'] = round(os.getloadavg()[0], 2)
    write_results(a.out, results)


if __name__ == '__main__':
    main()
