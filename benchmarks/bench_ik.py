"""Cost of one IK step (FK + Jacobian + solver, and the full RateIK.step) per method [us].

    .venv/bin/python benchmarks/bench_ik.py [--repeat 7] [--number 5000]

Target: < 30 us per step. Writes benchmarks/results/ik.json.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from functools import partial
from pathlib import Path
import platform
import time

from bench_common import best_us, write_results
import numpy as np

from raptor_dynamics.model import RaptorModel
from raptor_ik import solvers
from raptor_ik.kinematics import pose_and_jacobian
from raptor_ik.rate_ik import RateIK, RateIKConfig

Q = np.array([0.3, 0.5, -1.0, 0.4, -0.8, 0.2])  # a regular working configuration
TWIST = np.array([-0.02, 0.01, 0.01, 0.02, 0.0, -0.02])  # small: stays regular for the whole run
DT = 0.005
#: Timing on the process's CPU clock, so that other processes' load does not count.
cpu_us = partial(best_us, timer=time.process_time)


def solver_steps(model: RaptorModel):
    """One IK step per method: FK + Jacobian (one Pinocchio pass), one SVD, the solver."""
    lo, hi = model.lower, model.upper

    def make(solve):
        def step():
            _, _, J = pose_and_jacobian(model, Q)
            return solve(J, TWIST, svd=solvers.jacobian_svd(J))

        return step

    return {
        'inverse': make(solvers.solve_inverse),
        'pinv': make(lambda J, x, svd: solvers.solve_pinv(J, x, q=Q, lower=lo, upper=hi, svd=svd)),
        'transpose': make(solvers.solve_transpose),
        'dls': make(lambda J, x, svd: solvers.solve_dls(J, x, damping=0.01, svd=svd)),
        'adaptive_dls': make(solvers.solve_adaptive_dls),
    }


def main(argv: list[str] | None = None) -> None:
    """Measure, print, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=30)
    ap.add_argument('--number', type=int, default=1000)
    ap.add_argument('--out', type=Path, default=Path(__file__).parent / 'results' / 'ik.json')
    args = ap.parse_args(argv)
    model = RaptorModel.default()
    n, r = args.number, args.repeat
    _, _, J = pose_and_jacobian(model, Q)
    parts = {
        'fk_and_jacobian': cpu_us(lambda: pose_and_jacobian(model, Q), n, r),
        'svd_dgesdd': cpu_us(lambda: solvers.jacobian_svd(J), n, r),
        'numpy_svd_for_comparison': cpu_us(lambda: np.linalg.svd(J), n, r),
        'numpy_solve_for_comparison': cpu_us(lambda: np.linalg.solve(J, TWIST), n, r),
    }
    step = {name: cpu_us(fn, n, r) for name, fn in solver_steps(model).items()}
    rate = {}
    for method in solvers.METHODS:
        for closed in (False, True):
            cfg = replace(RateIKConfig(), method=method, closed_loop=closed)
            ik = RateIK(model, cfg, q0=Q)
            key = f'{method}_{"clik" if closed else "open_loop"}'
            # alternating twists keep every timed step near the same regular configuration
            rate[key] = cpu_us(lambda: (ik.step(DT, TWIST), ik.step(DT, -TWIST)), n // 2, r) / 2
    # near a singularity the limits stage probes one extra Jacobian + SVD
    q_near = model.q_init.copy()
    q_near[2] = -0.02
    ik = RateIK(model, RateIKConfig(), q0=q_near)
    near = cpu_us(lambda: (ik.step(DT, TWIST), ik.step(DT, -TWIST)), n // 2, r) / 2
    result = {
        'target_us': 30.0,
        'timer': f'process CPU time, best of {r} x {n} calls',
        'machine': {
            'python': platform.python_version(),
            'processor': platform.processor() or platform.machine(),
            'numpy': np.__version__,
        },
        'components_us': parts,
        'ik_step_us (fk+jacobian+svd+solver)': step,
        'rate_ik_step_us (full stepper incl. pose error, limits)': rate,
        'rate_ik_step_near_singularity_us (dls clik, probe active)': near,
    }
    for k, v in parts.items():
        print(f'{k:34s} {v:7.2f} us')
    for k, v in step.items():
        print(f'ik step {k:26s} {v:7.2f} us')
    for k, v in rate.items():
        print(f'RateIK.step {k:22s} {v:7.2f} us')
    print(f'RateIK.step near singularity (probe)  {near:7.2f} us')
    write_results(args.out, result)


if __name__ == '__main__':
    main()
