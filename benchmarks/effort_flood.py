"""How long 8 MB effort_cmd messages stall sim_plant (issue 29, attack 9b).

Starts sim_plant (realtime, its own domain on this machine only) and, in another process, a
publisher of `--messages` effort_cmd messages of 10^6 doubles (8 MB; sim_plant refuses them
unread, message_caps) every `--period` s after 3 s of quiet. Measures, in this process, the gaps
between joint_states arrivals while quiet and while flooded, and reads sim_plant's own worst loop
period from /diagnostics. Take the live lock first (`flock /tmp/raptor-live.lock ...`).

    .venv/bin/python benchmarks/effort_flood.py [--actuator hydraulic] [--messages 30]
        [--period 0.1] [--out benchmarks/results/effort_flood.json]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import time

from bench_common import write_results
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from sensor_msgs.msg import JointState

from raptor_bringup_scripts.process_group import (
    claim_domain_id,
    localhost_graph_env,
    stop_process_group,
)

BIN = Path(sys.executable).parent
DIES_WITH_US = ('setpriv', '--pdeathsig', 'TERM', '--')
QUIET = 3.0  # [s] before the first message
FLOOD = r"""
import array, sys, time
import rclpy
from std_msgs.msg import Float64MultiArray
count, period, quiet = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('effort_flood')
pub = node.create_publisher(Float64MultiArray, '/raptor/effort_cmd', 10)
while pub.get_subscription_count() == 0:
    time.sleep(0.05)
time.sleep(quiet)
msg = Float64MultiArray()
msg.data = array.array('d', [0.0] * 1_000_000)
for _ in range(count):
    pub.publish(msg)
    time.sleep(period)
time.sleep(1.0)
"""


def main() -> None:
    """Run sim_plant and the flood; print and save the gaps."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--actuator', default='hydraulic', choices=('ideal', 'hydraulic'))
    ap.add_argument('--messages', type=int, default=30)
    ap.add_argument('--period', type=float, default=0.1)
    ap.add_argument('--out', type=Path, default=Path('benchmarks/results/effort_flood.json'))
    a = ap.parse_args()
    env = dict(localhost_graph_env(dict(os.environ)), ROS_DOMAIN_ID=str(claim_domain_id()))
    os.environ.update(env)
    load = os.getloadavg()[0]
    plant = subprocess.Popen(  # killed with this process too (pdeathsig), even if it is killed
        [*DIES_WITH_US, str(BIN / 'sim_plant'), '--ros-args', '-r', '__ns:=/raptor']
        + ['-p', f'actuator:={a.actuator}'],
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    rclpy.init(args=[])
    node = rclpy.create_node('effort_flood_probe')
    arrivals: list[float] = []
    worst: list[tuple[float, float, int]] = []

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.endswith('sim_plant'):
                v = {kv.key: kv.value for kv in s.values}
                if 'loop_worst_period_ms' in v:
                    worst.append(
                        (
                            time.monotonic(),
                            float(v['loop_worst_period_ms']),
                            int(v.get('rejected_wrong_length', 0)),
                        )
                    )

    node.create_subscription(
        JointState, '/raptor/joint_states', lambda m: arrivals.append(time.monotonic()), 100
    )
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    flood = None
    try:
        deadline = time.monotonic() + 30.0
        while not arrivals and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        if not arrivals:
            raise SystemExit('no joint_states from sim_plant within 30 s')
        flood = subprocess.Popen(
            [*DIES_WITH_US, sys.executable, '-c', FLOOD, str(a.messages), str(a.period)]
            + [str(QUIET)],
            env=env,
        )
        started = time.monotonic()
        while flood.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.005)
    finally:
        if flood is not None and flood.poll() is None:
            flood.kill()
        stop_process_group(plant, 10.0)
    t = np.array(arrivals)
    gaps = np.diff(t)
    flooding = t[1:] > started + QUIET
    during = [w for w in worst if w[0] > started + QUIET]
    results = {
        'actuator': a.actuator,
        'messages': a.messages,
        'message_bytes': 8_000_020,
        'period_s': a.period,
        'joint_states_gap_quiet_max_ms': round(float(gaps[~flooding].max()) * 1e3, 1),
        'joint_states_gap_flooded_max_ms': round(float(gaps[flooding].max()) * 1e3, 1),
        'joint_states_gaps_over_30_ms': int(np.sum(gaps[flooding] > 0.03)),
        'plant_loop_worst_period_ms': max((w[1] for w in during), default=None),
        'refused_unread': max((w[2] for w in worst), default=None),
        'load_avg_1min': round(load, 2),
        'load_avg_1min_end': round(os.getloadavg()[0], 2),
    }
    for key, value in results.items():
        print(f'{key}: {value}')
    write_results(a.out, results)


if __name__ == '__main__':
    main()
