"""`raptor_excitation`: optimise an identification excitation that trajectory_controller accepts.

raptor_dynamics.excitation optimises the Fourier-series excitation (the base regressor's
condition number within the joint, speed, acceleration and torque limits). The arm's keep-out
model (`raptor_ik.keep_out`: the volumes and the links' self-collision) is raptor_ik's, and
raptor_ik depends on raptor_dynamics; this command lives in raptor_control, which depends on
both and holds trajectory_controller's path check. It passes the keep-out to the optimiser as a
constraint on its time grid (`keep_out_clearance`: every pair's distance at least the margin plus
`padding`, for the motion between grid points), then checks the result as trajectory_controller
will (`controller_refusal`).
"""

from __future__ import annotations

import os

# Small dense problems on few cores: OpenBLAS threads spinning against each other make them
# 10-30x slower (raptor_dynamics.excitation). Set before numpy is imported.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import argparse
from pathlib import Path
import sys

import numpy as np

from raptor_control.jtc import Goal, JtcCore
from raptor_control.path_check import ArmPathCheck
from raptor_control.spline import State
from raptor_control.tolerances import Tolerances
from raptor_control.trajectory_controller_params import SPECS as CONTROLLER_SPECS
from raptor_description.config import load_config
from raptor_description.joint_trajectory import check_trajectory, Limits, Rejected, Rules
from raptor_dynamics.excitation import (
    check_limits,
    Clearance,
    ExcitationProfile,
    FourierTrajectory,
    optimise_excitation,
    save_trajectory,
)
from raptor_dynamics.excitation_msg import trajectory_message
from raptor_dynamics.excitation_player_params import SPECS as PLAYER_SPECS
from raptor_dynamics.model import load_model, RaptorModel
from raptor_ik.keep_out import KeepOut, load_keep_out

#: Pairs farther apart than this [m] are constant in the constraint (no gradient needed).
REACH = 0.3


def _defaults(specs) -> dict:
    return {s.name: s.default for s in specs}


def keep_out_clearance(keep_out: KeepOut, floor: float, reach: float = REACH) -> Clearance:
    """Return the optimiser's keep-out constraint: min(distance, reach) - floor [m] per pair.

    With its gradient (`KeepOut.distance_gradients`; zero beyond `reach`).
    """
    pairs, nv = len(keep_out.pairs), keep_out.model.nv

    def clearance(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, dg = np.empty((len(q), pairs)), np.empty((len(q), pairs, nv))
        for k, qk in enumerate(q):
            d, dg[k] = keep_out.distance_gradients(qk, reach)
            g[k] = np.minimum(d, reach) - floor
        return g, dg

    return clearance


def controller_refusal(
    traj: FourierTrajectory,
    keep_out: KeepOut,
    q_from: np.ndarray | None = None,
    margin: float | None = None,
) -> str | None:
    """Why trajectory_controller would refuse what excitation_player sends, or None.

    The profile at excitation_player's defaults from q_from [rad] (default: the trajectory's
    start), checked as trajectory_controller checks a goal at its defaults (margin: its
    safety_margin [m] unless given): the points (`check_trajectory`), then at the start the whole
    interpolated path from the hold at q_from (`JtcCore` with `ArmPathCheck`).
    """
    tc, ep = _defaults(CONTROLLER_SPECS), _defaults(PLAYER_SPECS)
    q_from = traj(0.0)[0] if q_from is None else np.asarray(q_from, float)
    profile = ExcitationProfile(traj, q_from, ep['periods'], ep['approach_time'])
    msg = trajectory_message(profile, ep['point_period'])
    names = tuple(load_config().joints.names)
    limits = Limits.of_arm(load_config(), tc['acceleration_limit'])
    try:
        trajectory = check_trajectory(Rules(names, limits), msg.joint_names, msg.points)
    except Rejected as exc:
        return exc.reason
    margin = tc['safety_margin'] if margin is None else margin
    check = ArmPathCheck(limits, names, 1.0 / tc['rate'], keep_out, margin)
    jtc = JtcCore(names, 1.0 / tc['rate'], check)
    tolerances = Tolerances.defaults(
        tc['path_tolerance'],
        tc['goal_tolerance'],
        tc['stopped_velocity_tolerance'],
        tc['goal_time'],
    )
    hold = State(q_from, np.zeros(len(names)), np.zeros(len(names)))
    refusals = jtc.submit(Goal(trajectory, 0.0, tolerances, 'excitation'), 0.0)
    refusals += jtc.update(0.0, hold, hold).outcomes
    return next((o.text for o in refusals if not o.succeeded), None)


def main(argv: list[str] | None = None) -> int:
    """`raptor_excitation --out FILE.yaml`: optimise, check as trajectory_controller, write."""
    tc = _defaults(CONTROLLER_SPECS)
    ap = argparse.ArgumentParser(
        description='Optimise a Fourier-series excitation trajectory (Swevers) for '
        'identification: minimum condition number of the base regressor, inside the limits '
        'and clear of the keep-out volumes and of the arm itself.'
    )
    ap.add_argument('--out', type=Path, required=True, help='trajectory YAML to write')
    ap.add_argument(
        '--model-file', default='', help='overlay or arm YAML (default: packaged raptor.yaml)'
    )
    ap.add_argument('--period', type=float, default=10.0, help='period [s] (default 10)')
    ap.add_argument('--harmonics', type=int, default=5, help='harmonics per joint (default 5)')
    ap.add_argument(
        '--velocity-fraction', type=float, default=0.8, help='of the velocity limits (default 0.8)'
    )
    ap.add_argument('--max-acceleration', type=float, default=3.0, help='[rad/s^2] (default 3)')
    ap.add_argument(
        '--min-tool-z', type=float, default=-1.0, help='flange z above this [m] (default -1)'
    )
    ap.add_argument(
        '--keep-out-file',
        default='',
        help='keep-out volumes YAML (default: raptor_description config/keep_out.yaml)',
    )
    ap.add_argument(
        '--safety-margin',
        type=float,
        default=tc['safety_margin'],
        help=f"trajectory_controller's safety_margin [m] (default {tc['safety_margin']:g})",
    )
    ap.add_argument(
        '--padding',
        type=float,
        default=0.01,
        help='more clearance on the time grid, for the motion between its points [m] (0.01)',
    )
    ap.add_argument('--starts', type=int, default=1, help='random starts (default 1)')
    ap.add_argument(
        '--iterations', type=int, default=60, help='SLSQP iterations per start (default 60)'
    )
    ap.add_argument('--seed', type=int, default=0)
    a = ap.parse_args(argv)
    model: RaptorModel = load_model(a.model_file)
    keep_out = KeepOut(model, load_keep_out(a.keep_out_file or None))
    start = float(np.min(keep_out.distances(model.q_init)))
    # As trajectory_controller: a start inside the margin may move away, never deeper.
    floor = min(a.safety_margin + a.padding, start)
    res = optimise_excitation(
        model,
        a.period,
        a.harmonics,
        velocity_fraction=a.velocity_fraction,
        max_acceleration=a.max_acceleration,
        min_tool_z=a.min_tool_z,
        starts=a.starts,
        max_iterations=a.iterations,
        seed=a.seed,
        keep_out=keep_out_clearance(keep_out, floor),
        log=lambda s: print(s, flush=True),
    )
    problems = check_limits(
        model,
        res.trajectory,
        velocity_fraction=a.velocity_fraction,
        max_acceleration=a.max_acceleration,
        min_tool_z=a.min_tool_z,
    )
    refusal = controller_refusal(res.trajectory, keep_out, margin=a.safety_margin)
    if refusal:
        problems.append(f'trajectory_controller would refuse it: {refusal}')
    q = res.trajectory(np.linspace(0.0, a.period, 2000, endpoint=False))[0]
    closest = min(float(np.min(keep_out.distances(qk))) for qk in q)
    save_trajectory(
        res.trajectory,
        a.out,
        f'Excitation for identification (raptor_excitation): period {a.period} s, {a.harmonics} '
        f'harmonics,\nstarts and ends at rest at q_start; scaled condition number of the base '
        f'regressor {res.condition:.1f};\nkeep-out ({len(keep_out.volumes)} volumes and '
        f'self-collision): closest {closest:.3f} m (margin {a.safety_margin:g} m).',
    )
    print(
        f'condition number {res.initial_condition:.1f} -> {res.condition:.1f} in '
        f'{res.seconds:.1f} s; keep-out: closest {closest:.3f} m; wrote {a.out}'
        + (f'; problems: {problems}' if problems else '')
    )
    return 1 if problems else 0


if __name__ == '__main__':
    sys.exit(main())
