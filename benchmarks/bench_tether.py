"""Tether delay vs tracking and stop: topside.sh and rov.sh across a tether at 0, 50 and 200 ms.

    .venv/bin/python benchmarks/bench_tether.py [--delays 0 0.05 0.2] [--loopback]

The scenario of tests/test_tether_system.py (tether_scenario):
two network namespaces joined by a veth (root; loopback with --loopback or where
namespaces cannot be made), the scripted tether profile (a steady ~0.13 m/s move,
deadman released while moving), jitter 10 ms and 1 % loss where the delay is > 0,
applied with tc netem when the kernel has it, through tether_relay otherwise. Per
delay: ROV-side tracking error (measured vs the setpoints it received, worst joint
RMS and max, rad), the setpoint lag and the end-effector lag (s), and the stop
after the deadman release: tool travel (m) and time until every joint is below
0.05 rad/s (s). One counted run per delay (a run whose tool met a joint limit
early is repeated, see MIN_TRAVEL) on a shared 2-core machine: the load average at
the start is recorded. Writes benchmarks/results/tether.json.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import platform
import sys
import tempfile
import time

from bench_common import write_results

from raptor_bringup_scripts.tether.tether_net import (
    netns_unavailable_reason,
    remove_stale,
    TetherNet,
)
from raptor_bringup_scripts.tether.tether_relay import TetherConditions
from raptor_description.config import load_config

# The tether harness lives with the tests it serves.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))
from tether_scenario import (
    analyse,
    load_recording,
    LocalProcesses,
    run_scenario,  # noqa: E402
    stop_bound,
    tether_tuning,
)

BRAKING_MARGIN = 0.5  # s, as in tests/test_tether_system.py
#: A run counts when the tool moved this far [m] of the ~0.73 m commanded: the sim arm's start
#: pose varies (it sinks while held before the pilot moves), and from some poses joint 2 meets
#: its limit early; such a run is repeated (up to MAX_ATTEMPTS, each attempt's travel recorded).
MIN_TRAVEL = 0.5
MAX_ATTEMPTS = 3


def _domain() -> None:
    """Claim a ROS domain of its own (the test suite's lock files), unless ROS_DOMAIN_ID is set."""
    if 'ROS_DOMAIN_ID' in os.environ:
        return
    import fcntl

    for domain in range(101, 0, -1)[1:]:
        f = open(f'/tmp/raptor_ros_domain_{domain}.lock', 'w')  # noqa: SIM115 (held for the run)
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        globals()['_DOMAIN_LOCK'] = f
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        return
    sys.exit('no free ROS_DOMAIN_ID')


def main() -> None:
    """Run each delay, print a table, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--delays', type=float, nargs='+', default=[0.0, 0.05, 0.2])
    ap.add_argument(
        '--loopback', action='store_true', help='both scripts on loopback (relay) even as root'
    )
    ap.add_argument('--out', type=Path, default=Path(__file__).parent / 'results' / 'tether.json')
    a = ap.parse_args()
    _domain()
    os.environ.pop('ROS_STATIC_PEERS', None)
    reason = 'requested (--loopback)' if a.loopback else netns_unavailable_reason()
    cfg = load_config()
    results: dict = {
        'machine': platform.processor() or platform.machine(),
        'python': platform.python_version(),
        'load_average_1min_at_start': os.getloadavg()[0],
        'cpus': os.cpu_count(),
        'hosts': f'loopback ({reason})' if reason else 'two network namespaces joined by a veth',
        'tuning': tether_tuning(),
        'runs': [],
    }
    t_all = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='bench_tether_') as tmp:
        for i, delay in enumerate(a.delays):
            cond = TetherConditions(delay, 0.01 if delay > 0 else 0.0, 0.01 if delay > 0 else 0.0)
            attempts = []
            for attempt in range(MAX_ATTEMPTS):
                procs = LocalProcesses(Path(tmp) / f'logs{i}_{attempt}')
                net = None
                try:
                    if not reason:
                        remove_stale()
                        net = TetherNet(f'{os.getpid()}_{i}{attempt}').open()
                    run = run_scenario(
                        Path(tmp) / f'run{i}_{attempt}',
                        procs,
                        cond,
                        net,
                        log=lambda s: print(s, flush=True),
                    )
                finally:
                    procs.stop_all()
                    if net is not None:
                        net.close()
                m = analyse(load_recording(run.topside_mcap, run.rov_mcap, cfg), cfg)
                attempts.append(round(m['measured_travel_m'], 3))
                if m['measured_travel_m'] >= MIN_TRAVEL:
                    break
                print(
                    f'  the tool moved {m["measured_travel_m"]:.3f} m of '
                    f'{m["commanded_travel_m"]:.3f} m (a joint '
                    'limit before the release): run again',
                    flush=True,
                )
            bound = stop_bound(cond, m['max_commanded_joint_speed_rad_s'], BRAKING_MARGIN)[
                'release'
            ]
            row = {
                'delay_s': delay,
                'jitter_s': cond.jitter,
                'loss': cond.loss,
                'tether': run.how,
                'attempts_travel_m': attempts,
                'wall_s': round(run.wall_s, 1),
                'stop_time_bound_s': bound,
                **m,
            }
            results['runs'].append(row)
            print(
                f'delay {delay * 1e3:4.0f} ms: tracking RMS {m["tracking_rms_rad"]:.4f} rad (max '
                f'{m["tracking_max_rad"]:.4f}), setpoint lag '
                f'{m["setpoint_lag_s"]["median"] * 1e3:.0f} ms, tool lag '
                f'{m["ee_lag_s"] * 1e3:.0f} ms, stop {m["stop_distance_m"] * 1e3:.1f} mm in '
                f'{m["stop_time_s"]} s (bound {bound:.2f} s)',
                flush=True,
            )
    results['total_wall_s'] = round(time.monotonic() - t_all, 1)
    print(
        '\n| delay [ms] | tracking RMS [rad] | tracking max [rad] '
        '| tool lag [ms] | stop distance [mm] | stop time [s] |'
    )
    print('|---|---|---|---|---|---|')
    for r in results['runs']:
        st = f'{r["stop_time_s"]:.2f}' if r['stop_time_s'] is not None else 'no stop'
        print(
            f'| {r["delay_s"] * 1e3:.0f} | {r["tracking_rms_rad"]:.4f} | '
            f'{r["tracking_max_rad"]:.4f} | {r["ee_lag_s"] * 1e3:.0f} | '
            f'{r["stop_distance_m"] * 1e3:.1f} | {st} |'
        )
    write_results(a.out, results)


if __name__ == '__main__':
    main()
