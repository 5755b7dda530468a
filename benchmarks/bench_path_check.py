"""Cost of trajectory_controller's pre-start path check [ms], on the excitation trajectory.

    .venv/bin/python benchmarks/bench_path_check.py [--repeat 5]

The check (`ArmPathCheck`: the spline sampled at the controller's rate, every sample against the
joint limits, the samples against the keep-out) runs in the node's executor when a goal starts,
so its time is a stall of that executor. Timed on the packaged excitation trajectory as
excitation_player sends it at its defaults (30 s: 3 periods of 10 s), from a
hold at its start, as `raptor_excitation` checks it; best of `repeat` on the thread's CPU clock:
- `sample`: the spline sampled (`sample_path`);
- `keep_out`: the keep-out over the sampled positions;
- `check`: the whole check.
Writes benchmarks/results/path_check.json.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import platform
import time

from bench_common import write_results
import numpy as np

from raptor_control import trajectory_controller_node as controller_node
from raptor_control.path_check import ArmPathCheck, sample_path
from raptor_control.spline import Spline, State
from raptor_description.config import load_config
from raptor_description.joint_trajectory import check_trajectory, Limits, Rules
from raptor_dynamics.excitation import (
    default_excitation_path,
    ExcitationProfile,
    load_trajectory,
)
from raptor_dynamics.excitation_msg import trajectory_message
from raptor_dynamics.excitation_player_params import SPECS as PLAYER_SPECS
from raptor_dynamics.model import RaptorModel
from raptor_ik.keep_out import KeepOut, load_keep_out

RESULTS = Path(__file__).parent / 'results' / 'path_check.json'


def excitation_spline() -> tuple[Spline, float, Limits, dict]:
    """Return the excitation goal's spline from a hold at its start, period [s], limits, specs."""
    tc = {s.name: s.default for s in controller_node.SPECS}
    ep = {s.name: s.default for s in PLAYER_SPECS}
    traj = load_trajectory(default_excitation_path())
    q0 = traj(0.0)[0]
    msg = trajectory_message(
        ExcitationProfile(traj, q0, ep['periods'], ep['approach_time']), ep['point_period']
    )
    names = controller_node.NAMES
    limits = Limits.of_arm(load_config(), tc['acceleration_limit'])
    t = check_trajectory(Rules(names, limits), msg.joint_names, msg.points)
    hold = State(q0, np.zeros(len(names)), np.zeros(len(names)))
    return Spline(0.0, t.times, t.q, t.qd, t.qdd, 0.0, hold), 1.0 / tc['rate'], limits, tc


def best_ms(fn, repeat: int) -> float:
    """Best-of-`repeat` CPU time of fn() [ms]."""
    best = float('inf')
    for _ in range(repeat):
        t0 = time.thread_time_ns()
        fn()
        best = min(best, (time.thread_time_ns() - t0) / 1e6)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    args = ap.parse_args()
    spline, period, limits, tc = excitation_spline()
    keep_out = KeepOut(RaptorModel.default(), load_keep_out())
    check = ArmPathCheck(limits, controller_node.NAMES, period, keep_out, tc['safety_margin'])
    assert check(spline, 0.0) is None, 'the excitation trajectory is refused'
    times, q, _, _ = sample_path(spline, 0.0, period)
    results = {
        'host': platform.node(),
        'duration_s': round(spline.end, 2),
        'samples': len(times),
        'sample_ms': round(best_ms(lambda: sample_path(spline, 0.0, period), args.repeat), 2),
        'keep_out_ms': round(best_ms(lambda: check.keep_out_problem(q), args.repeat), 2),
        'check_ms': round(best_ms(lambda: check(spline, 0.0), args.repeat), 2),
    }
    for k, v in results.items():
        print(f'{k}: {v}')
    write_results(RESULTS, results)


if __name__ == '__main__':
    main()
